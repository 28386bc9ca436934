"""Affine models ``xdot = A x + B u + c`` of one cell (paper eq. "piecewise affine")."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from prts_verify.errors import DimensionError, NonFiniteError
from prts_verify.numeric import MODEL_ATOL, MODEL_RTOL, readonly

__all__ = ["AffineModel"]


@dataclass(frozen=True, eq=False)
class AffineModel:
    """Immutable affine model :math:`\\dot x = \\bar A x + \\bar B u + \\bar c` of one cell.

    .. math::  \\bar A = \\nabla_x f(x_e),\\quad \\bar B = g(x_e),\\quad
               \\bar c = f(x_e) - \\nabla_x f(x_e) x_e

    Parameters
    ----------
    A : (n, n) array
    B : (n, m) array
    c : (n,) array
    x_e : (n,) array, optional
        The linearization (or identification) centre, kept for the local form
        :math:`\\dot x = f(x_e) + A (x - x_e) + B u`.
    source : str
        Provenance: ``"linearization"``, ``"identified"``, ...
    enclosure : ModelEnclosure, optional
        Rigorous radii of the difference between these float numbers and the exact centre
        linearization they stand for (:mod:`prts_verify.dynamics.enclosure`). ``None`` for
        identified models: those are data, and guarantees about them are relative to them.

    Notes
    -----
    Paper: eq. (piecewise affine). Arrays are stored as read-only float64 copies; the
    exact checkers convert them losslessly with ``Fraction(float)``, so they see the very
    numbers the float solver saw. Compare two models with :meth:`allclose` or
    :meth:`equals`, not ``==``.
    """

    A: np.ndarray
    B: np.ndarray
    c: np.ndarray
    x_e: np.ndarray | None = None
    source: str = "linearization"
    diagnostics: dict = field(default_factory=dict, compare=False)
    enclosure: Any = field(default=None, compare=False)

    def __post_init__(self) -> None:
        A = np.array(self.A, dtype=np.float64)
        B = np.array(self.B, dtype=np.float64)
        c = np.array(self.c, dtype=np.float64).reshape(-1)
        if A.ndim != 2 or A.shape[0] != A.shape[1]:
            raise DimensionError(f"AffineModel: A must be square (n, n), got shape {A.shape}")
        n = A.shape[0]
        if B.ndim != 2 or B.shape[0] != n:
            raise DimensionError(f"AffineModel: B must have shape ({n}, m), got {B.shape}")
        if c.shape != (n,):
            raise DimensionError(f"AffineModel: c must have shape ({n},), got {c.shape}")
        for name, arr in (("A", A), ("B", B), ("c", c)):
            if not np.all(np.isfinite(arr)):
                raise NonFiniteError(f"AffineModel: {name} has non-finite entries")
        object.__setattr__(self, "A", readonly(A))
        object.__setattr__(self, "B", readonly(B))
        object.__setattr__(self, "c", readonly(c))
        if self.x_e is not None:
            x_e = np.array(self.x_e, dtype=np.float64).reshape(-1)
            if x_e.shape != (n,):
                raise DimensionError(f"AffineModel: x_e must have shape ({n},), got {x_e.shape}")
            object.__setattr__(self, "x_e", readonly(x_e))

    @classmethod
    def from_checked(cls, A: np.ndarray, B: np.ndarray, c: np.ndarray, x_e: np.ndarray | None = None,
                source: str = "linearization") -> AffineModel:
        """A model from arrays the caller has already validated: float64, shapes ``(n, n)``,
        ``(n, m)``, ``(n,)`` (and ``x_e`` ``(n,)``), finite.

        For batches of models built from one checked array (a mission's lookahead makes
        thousands): the per-model checks of ``__init__`` are skipped, the copies are kept --
        the arrays are stored read-only, as ``__init__`` stores them.

        Parameters
        ----------
        A, B, c : arrays
            The model's matrices and offset (paper eq. "piecewise affine").
        x_e : (n,) array, optional
            The centre.
        source : str
            Provenance, as for the constructor.
        """
        obj = object.__new__(cls)
        for name, val in (("A", A), ("B", B), ("c", c)):
            object.__setattr__(obj, name, readonly(np.array(val, dtype=np.float64)))
        object.__setattr__(obj, "x_e", None if x_e is None else readonly(np.array(x_e, dtype=np.float64)))
        object.__setattr__(obj, "source", source)
        object.__setattr__(obj, "diagnostics", {})
        object.__setattr__(obj, "enclosure", None)
        return obj

    @property
    def n(self) -> int:
        """State dimension."""
        return self.A.shape[0]

    @property
    def m(self) -> int:
        """Control dimension."""
        return self.B.shape[1]

    def velocity(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Evaluate :math:`A x + B u + c`; ``x`` (…, n) and ``u`` (…, m) broadcast."""
        x = np.asarray(x, dtype=np.float64)
        u = np.asarray(u, dtype=np.float64)
        if x.shape[-1] != self.n or u.shape[-1] != self.m:
            raise DimensionError(
                f"AffineModel.velocity: expected x (..., {self.n}) and u (..., {self.m}), "
                f"got {x.shape} and {u.shape}"
            )
        return x @ self.A.T + u @ self.B.T + self.c

    def allclose(self, other: AffineModel, *, rtol: float = MODEL_RTOL, atol: float = MODEL_ATOL) -> bool:
        """Whether two models agree entrywise to the given tolerances.

        Parameters
        ----------
        other : AffineModel
            The model to compare with.
        rtol, atol : float
            Relative and absolute tolerances of ``numpy.allclose`` (defaults
            :data:`~prts_verify.numeric.MODEL_RTOL`, :data:`~prts_verify.numeric.MODEL_ATOL`).
        """
        return (
            self.A.shape == other.A.shape
            and self.B.shape == other.B.shape
            and bool(np.allclose(self.A, other.A, rtol=rtol, atol=atol))
            and bool(np.allclose(self.B, other.B, rtol=rtol, atol=atol))
            and bool(np.allclose(self.c, other.c, rtol=rtol, atol=atol))
        )

    def equals(self, other: AffineModel) -> bool:
        """Exact (bitwise) equality of A, B, c.

        Parameters
        ----------
        other : AffineModel
            The model to compare with.
        """
        return self.allclose(other, rtol=0.0, atol=0.0)

    def __repr__(self) -> str:
        return f"AffineModel(n={self.n}, m={self.m}, source={self.source!r})"

    def _repr_html_(self) -> str:
        def mat(a: np.ndarray) -> str:
            a2 = np.atleast_2d(a)
            rows = "".join("<tr>" + "".join(f"<td>{v:.4g}</td>" for v in r) + "</tr>" for r in a2)
            return f"<table style='display:inline-table'>{rows}</table>"

        return (
            f"<b>AffineModel</b> ({self.source}, n={self.n}, m={self.m})<br>"
            f"A = {mat(self.A)} B = {mat(self.B)} c = {mat(self.c.reshape(-1, 1))}"
        )
