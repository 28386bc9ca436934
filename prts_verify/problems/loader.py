"""Problem files (docs/specification.md#section-3): TOML in, validated :class:`Problem` out.

A problem states the system ``xdot = f(x) + g(x) u`` as formula strings over declared
symbols, its assumed Lipschitz constants ``L_df``, ``L_g`` (Assumption 2), the partition
of the state box, the control polytope ``P_u`` (Assumption 1) and the mission (start
``x_0``, target ``x*``, ``gamma`` of eq. (unknown weight), ``N`` of Algorithm 2).

Every malformed file gets a :class:`~prts_verify.errors.ProblemFileError` that names the
key and what was expected. Unknown keys are rejected too: a typo (``gama = 100``) must
not silently fall back to a default.

Decimal numbers are read as the exact decimal they spell (``8.5`` is ``17/2``): TOML is
text, and what the author wrote is a decimal, not the nearest binary float.
"""

from __future__ import annotations

import keyword
import math
import numbers
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp

from prts_verify.errors import DimensionError, PartitionError, ProblemFileError, PrtsError
from prts_verify.geometry import Polytope
from prts_verify.numeric import format_exact, to_exact_fraction
from prts_verify.partition import GridPartition, Partition, PolytopePartition
from prts_verify.problems.expressions import CONSTANTS, FUNCTION_NAMES, parse_formula
from prts_verify.problems.smooth import check_smooth_on_box
from prts_verify.problems.world_table import MuJoCoModelSpec, parse_velocity_error, parse_world_table
from prts_verify.specs.labels import Specification, parse_specification

__all__ = ["Problem", "MissionSpec", "load_problem", "parse_problem", "builtin_problem", "BUILTIN_DIR"]

BUILTIN_DIR = Path(__file__).resolve().parent

_TOP_KEYS = {"name", "description", "system", "partition", "control_set", "mission", "labels", "specification",
             "world"}
_SYSTEM_KEYS = {"state", "control", "f", "g", "L_df", "L_g", "L_dg"}
_MISSION_KEYS = {"start", "target", "gamma", "sysid_samples", "sysid_dt", "sysid_u_scale", "seed", "max_iterations", "bounds",
                 "soundness", "planner", "transit", "lookahead_radius", "model_bounds"}


@dataclass(frozen=True)
class MissionSpec:
    """The ``[mission]`` table: Problem 1's ``x_0`` and ``x*`` plus the planner's settings."""

    start: tuple[Fraction, ...]
    target: tuple[Fraction, ...]
    gamma: float = 100.0
    sysid_samples: int = 100
    sysid_dt: float | None = None
    sysid_u_scale: float | None = None
    seed: int = 0
    max_iterations: int | None = None
    bounds: str = "tight"
    soundness: str = "pwa"
    planner: str | None = None  # None: the planner's default
    transit: bool | None = None  # None: what the planner needs
    lookahead_radius: float | None = None  # cell widths; None: what the planner needs
    model_bounds: str | None = None  # "auto" | "on" | "off"; None: the mission default

    @property
    def start_float(self) -> np.ndarray:
        """The start state as floats."""
        return np.array([float(v) for v in self.start])

    def _items(self) -> list[tuple[str, str]]:
        """The keys that say something, as text (exact coordinates in decimal, unset options left out)."""
        def pt(p: tuple[Fraction, ...]) -> str:
            return "(" + ", ".join(format_exact(v) for v in p) + ")"

        out = [("start", pt(self.start)), ("target", pt(self.target)), ("gamma", f"{self.gamma:g}"),
               ("sysid_samples", str(self.sysid_samples)), ("seed", str(self.seed)), ("bounds", self.bounds),
               ("soundness", self.soundness)]
        for k in ("sysid_dt", "sysid_u_scale", "max_iterations", "planner", "transit", "lookahead_radius",
                  "model_bounds"):
            v = getattr(self, k)
            if v is not None:
                out.append((k, str(v).lower() if isinstance(v, bool) else str(v)))
        return out

    def __repr__(self) -> str:
        return "MissionSpec(" + ", ".join(f"{k}={v}" for k, v in self._items()) + ")"

    def _repr_html_(self) -> str:
        import html

        rows = "".join(f"<tr><td>{html.escape(k)}</td><td>{html.escape(v)}</td></tr>" for k, v in self._items())
        return f"<b>MissionSpec</b><table>{rows}</table>"

    @property
    def target_float(self) -> np.ndarray:
        """The target state as floats."""
        return np.array([float(v) for v in self.target])


@dataclass(frozen=True, eq=False)
class Problem:
    """A validated problem: symbols, formulas, constants, partition, ``P_u``, mission."""

    name: str
    state_symbols: tuple[sp.Symbol, ...]
    control_symbols: tuple[sp.Symbol, ...]
    f_exprs: tuple[sp.Expr, ...]
    g_exprs: tuple[tuple[sp.Expr, ...], ...]
    L_df: float
    L_g: float
    partition: Partition
    control_set: Polytope
    mission: MissionSpec | None
    description: str = ""
    source: str = ""
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False)
    # [labels] / [specification] (docs/specification.md#section-5); None: F target
    specification: Specification | None = None
    world: MuJoCoModelSpec | None = None  # the [world.mujoco] table (prts_verify.problems.world_table)
    velocity_error: float | None = None  # [world] velocity_error: the stated bound of each measured velocity
    #: optional bound of g's second derivative ([system] L_dg); None: not stated
    L_dg: float | None = None

    @property
    def n(self) -> int:
        """State dimension."""
        return len(self.state_symbols)

    @property
    def m(self) -> int:
        """Control dimension."""
        return len(self.control_symbols)

    @property
    def P_u(self) -> Polytope:
        """The control polytope ``P_u`` (paper Assumption 1)."""
        return self.control_set

    def system(self):  # -> ControlAffineSystem (imported lazily: sympy lambdify is not free)
        """The :class:`~prts_verify.dynamics.system.ControlAffineSystem` of this problem."""
        from prts_verify.dynamics.system import ControlAffineSystem

        return ControlAffineSystem.from_problem(self)

    def summary(self) -> str:
        """A readable multi-line summary (``prts-verify problem show``)."""
        lines = [f"problem {self.name!r}" + (f" -- {self.description}" if self.description else "")]
        if self.source:
            lines.append(f"  file      {self.source}")
        xs = ", ".join(s.name for s in self.state_symbols)
        us = ", ".join(s.name for s in self.control_symbols)
        lines.append(f"  state     x = ({xs})  n = {self.n}")
        lines.append(f"  control   u = ({us})  m = {self.m}")
        lines.append("  dynamics  xdot = f(x) + g(x) u")
        for s, e in zip(self.state_symbols, self.f_exprs):
            lines.append(f"    f[{s.name}] = {e}")
        for i, row in enumerate(self.g_exprs):
            lines.append(f"    g[{i}]   = [{', '.join(str(e) for e in row)}]")
        lines.append(f"  Lipschitz L_df = {self.L_df}, L_g = {self.L_g}  (stated assumptions; check with `prts-verify lipschitz`)")
        P = self.partition
        if isinstance(P, GridPartition):
            box = " x ".join(f"[{a}, {b}]" for a, b in zip(P.lower, P.upper))
            lines.append(f"  partition grid {'x'.join(map(str, P.shape))} over {box}, cell width {', '.join(map(str, P.h))}")
            # closed form: a 2000 x 2000 grid is summarized without building its 16 million edges
            from prts_verify.problems.check import grid_counts

            ncells, nedges = grid_counts(P.shape)
        else:
            lines.append(f"  partition {len(P.cells)} polytopic cells")
            ncells, nedges = len(P.cells), len(P.candidate_edges())
        lines.append(f"            {ncells} cells, {nedges} candidate edges")
        U = self.control_set
        if U.is_box:
            box = " x ".join(f"[{-U.b[2 * k]}, {U.b[2 * k + 1]}]" for k in range(U.n))
            lines.append(f"  P_u       box {box}")
        else:
            lines.append(f"  P_u       polytope with {U.num_facets} facets, {U.num_vertices} vertices")
        if self.mission is not None:
            M = self.mission
            fmt = lambda p: "(" + ", ".join(str(float(v)) for v in p) + ")"  # noqa: E731
            lines.append(f"  mission   start {fmt(M.start)} in cell {P.locate(M.start)}, target {fmt(M.target)} in cell {P.locate(M.target)}")
            lines.append(f"            gamma = {M.gamma}, N = {M.sysid_samples} identification samples, seed {M.seed}, bounds {M.bounds!r}, soundness {M.soundness!r}")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"Problem({self.name!r}, n={self.n}, m={self.m}, cells={len(self.partition.cells)})"

    def _repr_html_(self) -> str:
        return "<pre>" + self.summary().replace("<", "&lt;") + "</pre>"


# ---------------------------------------------------------------------------- helpers
def _exact_number(value: object, key: str) -> Fraction:
    if isinstance(value, float):  # numpy.float64 too (a float subclass), from a dict built in Python
        if not math.isfinite(value):
            raise ProblemFileError(f"{key}: expected a finite number, got {value!r}")
        # The shortest repr spells the decimal the author wrote; float.__repr__, because a
        # numpy float's own repr is "np.float64(8.5)".
        return Fraction(float.__repr__(value))
    if isinstance(value, bool) or not isinstance(value, (str, numbers.Number)):
        raise ProblemFileError(f"{key}: expected a number, got {type(value).__name__} ({value!r})")
    try:
        # numeric's rule: exact rationals (Fraction, sympy.Rational, gmpy2.mpq, Decimal) exactly,
        # other floating-point types (sympy.Float, mpfr) refused: a file states decimals
        return to_exact_fraction(value, name=key)
    except PrtsError as e:
        raise ProblemFileError(str(e)) from e


def _vector(value: object, key: str, length: int | None = None) -> tuple[Fraction, ...]:
    if not isinstance(value, list):
        raise ProblemFileError(f"{key}: expected an array of numbers, got {type(value).__name__}")
    out = tuple(_exact_number(v, f"{key}[{i}]") for i, v in enumerate(value))
    if length is not None and len(out) != length:
        raise ProblemFileError(f"{key}: expected {length} numbers, got {len(out)}")
    return out


def _table(doc: Mapping[str, Any], key: str, allowed: set[str] | None = None, required: bool = True) -> dict:
    if key not in doc:
        if required:
            raise ProblemFileError(f"missing table [{key}]")
        return {}
    t = doc[key]
    if not isinstance(t, dict):
        raise ProblemFileError(f"{key}: expected a table, got {type(t).__name__}")
    if allowed is not None:
        unknown = sorted(set(t) - allowed)
        if unknown:
            raise ProblemFileError(f"[{key}]: unknown key(s) {', '.join(unknown)} (allowed: {', '.join(sorted(allowed))})")
    return t


def _require(t: Mapping[str, Any], table: str, key: str) -> Any:
    if key not in t:
        raise ProblemFileError(f"{table}.{key}: missing key")
    return t[key]


def _positive_constant(value: object, key: str) -> float:
    x = _exact_number(value, key)
    if x < 0:
        raise ProblemFileError(f"{key}: a Lipschitz constant must be >= 0, got {x}")
    return float(x)


def _symbols(value: object, key: str) -> tuple[sp.Symbol, ...]:
    if not isinstance(value, list) or not value or not all(isinstance(s, str) for s in value):
        raise ProblemFileError(f"{key}: expected a non-empty array of symbol names")
    syms = []
    for i, s in enumerate(value):
        if not s.isidentifier() or s in CONSTANTS or s.startswith("_") or keyword.iskeyword(s):
            raise ProblemFileError(f"{key}[{i}]: {s!r} is not a valid symbol name")
        if s in FUNCTION_NAMES:
            # a state called sin would make "sin(x)" a product in the reader's eyes and a call in ours
            raise ProblemFileError(f"{key}[{i}]: {s!r} is a function name of the formulas; call the symbol otherwise")
        syms.append(sp.Symbol(s, real=True))
    if len(set(value)) != len(value):
        raise ProblemFileError(f"{key}: symbol names must be distinct, got {value}")
    return tuple(syms)


# ---------------------------------------------------------------------------- parsing
def parse_problem(doc: Mapping[str, Any], *, source: str = "") -> Problem:
    """Validate a parsed TOML document (a dict) into a :class:`Problem`.

    Parameters
    ----------
    doc : mapping
        The parsed TOML document.
    source : str
        Where it came from, for error messages.
    """
    if not isinstance(doc, Mapping):
        raise ProblemFileError("a problem must be a TOML table")
    unknown = sorted(set(doc) - _TOP_KEYS)
    if unknown:
        raise ProblemFileError(f"unknown top-level key(s) {', '.join(unknown)} (allowed: {', '.join(sorted(_TOP_KEYS))})")
    name = doc.get("name", Path(source).stem if source else "problem")
    if not isinstance(name, str):
        raise ProblemFileError(f"name: expected a string, got {type(name).__name__}")
    if not name.strip():
        # the name titles figures, tables and logs; leave the key out to use the file's name
        raise ProblemFileError("name: empty; give a short name or leave the key out (the file's name is used)")

    sysd = _table(doc, "system", _SYSTEM_KEYS)
    xs = _symbols(_require(sysd, "system", "state"), "system.state")
    us = _symbols(_require(sysd, "system", "control"), "system.control")
    clash = {s.name for s in xs} & {s.name for s in us}
    if clash:
        raise ProblemFileError(f"system: names used for both state and control: {sorted(clash)}")
    n, m = len(xs), len(us)
    f_raw = _require(sysd, "system", "f")
    if not isinstance(f_raw, list) or len(f_raw) != n:
        got = len(f_raw) if isinstance(f_raw, list) else type(f_raw).__name__
        raise ProblemFileError(f"system.f: expected {n} formulas (one per state), got {got}")
    f = tuple(parse_formula(e, xs, key=f"system.f[{i}]") for i, e in enumerate(f_raw))
    g_raw = _require(sysd, "system", "g")
    if not isinstance(g_raw, list) or len(g_raw) != n or not all(isinstance(r, list) and len(r) == m for r in g_raw):
        raise ProblemFileError(f"system.g: expected an {n} x {m} array of formulas ({n} rows of {m} entries)")
    g = tuple(tuple(parse_formula(e, xs, key=f"system.g[{i}][{j}]") for j, e in enumerate(r)) for i, r in enumerate(g_raw))
    L_df = _positive_constant(_require(sysd, "system", "L_df"), "system.L_df")
    L_g = _positive_constant(_require(sysd, "system", "L_g"), "system.L_g")
    # optional: bounds the second derivative of g, which makes identified models' error bounds
    # second order in the sample radius (prts_verify.dynamics.data_bounds)
    L_dg = _positive_constant(sysd["L_dg"], "system.L_dg") if "L_dg" in sysd else None

    part = _table(doc, "partition")
    try:
        if "cells" in part:
            extra = sorted(set(part) - {"cells"})
            if extra:
                raise ProblemFileError(f"[partition]: with 'cells', no other key is allowed (got {extra})")
            cells_raw = part["cells"]
            if not isinstance(cells_raw, list) or not cells_raw:
                raise ProblemFileError("partition.cells: expected a non-empty array of vertex lists")
            polys = []
            for k, c in enumerate(cells_raw):
                if not isinstance(c, list):
                    raise ProblemFileError(f"partition.cells[{k}]: expected an array of vertices")
                V = [_vector(v, f"partition.cells[{k}][{j}]", n) for j, v in enumerate(c)]
                polys.append(Polytope.from_vrep(V))
            partition: Partition = PolytopePartition(polys)
        else:
            unknown = sorted(set(part) - {"lower", "upper", "shape"})
            if unknown:
                raise ProblemFileError(f"[partition]: unknown key(s) {', '.join(unknown)} (a grid takes lower, upper, shape; or give cells)")
            lower = _vector(_require(part, "partition", "lower"), "partition.lower", n)
            upper = _vector(_require(part, "partition", "upper"), "partition.upper", n)
            shape = _require(part, "partition", "shape")
            if not isinstance(shape, list) or len(shape) != n or not all(isinstance(s, int) and not isinstance(s, bool) for s in shape):
                raise ProblemFileError(f"partition.shape: expected {n} positive integers, got {shape!r}")
            partition = GridPartition(lower, upper, shape)
    except ProblemFileError:
        raise
    except PrtsError as e:
        raise ProblemFileError(f"[partition]: {e}") from e

    cs = _table(doc, "control_set")
    try:
        if "A" in cs or "b" in cs:
            extra = sorted(set(cs) - {"A", "b"})
            if extra:
                raise ProblemFileError(f"[control_set]: an H-representation takes only A and b (got {extra})")
            A_raw = _require(cs, "control_set", "A")
            if not isinstance(A_raw, list):
                raise ProblemFileError("control_set.A: expected an array of rows")
            A = [_vector(r, f"control_set.A[{i}]", m) for i, r in enumerate(A_raw)]
            b = _vector(_require(cs, "control_set", "b"), "control_set.b", len(A))
            P_u = Polytope.from_hrep(A, b)
        else:
            unknown = sorted(set(cs) - {"lower", "upper"})
            if unknown:
                raise ProblemFileError(f"[control_set]: unknown key(s) {', '.join(unknown)} (a box takes lower, upper; or give A, b)")
            lo = _vector(_require(cs, "control_set", "lower"), "control_set.lower", m)
            hi = _vector(_require(cs, "control_set", "upper"), "control_set.upper", m)
            P_u = Polytope.box(lo, hi)
    except ProblemFileError:
        raise
    except PrtsError as e:
        raise ProblemFileError(f"[control_set]: {e}") from e

    mission = None
    if "mission" in doc:
        md = _table(doc, "mission", _MISSION_KEYS)
        start = _vector(_require(md, "mission", "start"), "mission.start", n)
        target = _vector(_require(md, "mission", "target"), "mission.target", n)
        for key, p in (("mission.start", start), ("mission.target", target)):
            if not partition.domain.contains(p):
                raise ProblemFileError(f"{key}: the point {tuple(float(v) for v in p)} lies outside the state box")
        if start == target:
            raise ProblemFileError("mission: start and target are the same point")
        gamma = float(_exact_number(md.get("gamma", 100), "mission.gamma"))
        if not gamma > 0:
            raise ProblemFileError(f"mission.gamma: expected a positive number, got {gamma}")
        N = md.get("sysid_samples", 100)
        # Algorithm 2's fit (dynamics.sysid.identify) has n + m + 1 parameters per row of
        # [A B c] plus the n m bilinear terms (x - x_c)_k u_l that absorb g's slope: fewer
        # samples leave it rank deficient and the mission would end stuck after it started.
        n_par = n + m + 1 + n * m
        if isinstance(N, bool) or not isinstance(N, int) or N < n_par:
            raise ProblemFileError(
                f"mission.sysid_samples: expected an integer >= {n_par} (n + m + 1 = {n + m + 1} parameters per row "
                f"of [A B c] and n m = {n * m} bilinear terms of Algorithm 2's fit), got {N!r}"
            )
        opt = {}
        for key in ("sysid_dt", "sysid_u_scale"):
            if key in md:
                v = float(_exact_number(md[key], f"mission.{key}"))
                if not v > 0:
                    raise ProblemFileError(f"mission.{key}: expected a positive number, got {v}")
                opt[key] = v
        seed = md.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ProblemFileError(f"mission.seed: expected a non-negative integer, got {seed!r}")
        max_it = md.get("max_iterations")
        if max_it is not None and (isinstance(max_it, bool) or not isinstance(max_it, int) or max_it <= 0):
            raise ProblemFileError(f"mission.max_iterations: expected a positive integer, got {max_it!r}")
        bounds = md.get("bounds", "tight")
        if bounds not in ("paper", "tight"):
            raise ProblemFileError(f"mission.bounds: expected 'paper' or 'tight', got {bounds!r}")
        soundness = md.get("soundness", "pwa")
        if soundness not in ("pwa", "nonlinear"):
            raise ProblemFileError(f"mission.soundness: expected 'pwa' or 'nonlinear', got {soundness!r}")
        planner = md.get("planner")
        if planner is not None and planner not in ("paper", "recoverable", "cautious", "informed"):
            raise ProblemFileError(
                f"mission.planner: expected 'paper', 'recoverable', 'cautious' or 'informed', got {planner!r}")
        transit = md.get("transit")
        if transit is not None and not isinstance(transit, bool):
            raise ProblemFileError(f"mission.transit: expected true or false, got {transit!r}")
        if "lookahead_radius" in md:
            r = float(_exact_number(md["lookahead_radius"], "mission.lookahead_radius"))
            if not r >= 0:
                raise ProblemFileError(f"mission.lookahead_radius: expected a number >= 0 (cell widths; 0 = off), got {r}")
            opt["lookahead_radius"] = r
        if "model_bounds" in md:
            mb = md["model_bounds"]
            if mb not in ("auto", "on", "off"):
                raise ProblemFileError(f"mission.model_bounds: expected 'auto', 'on' or 'off', got {mb!r}")
            opt["model_bounds"] = mb
        mission = MissionSpec(start, target, gamma, N, seed=seed, max_iterations=max_it, bounds=bounds,
                              soundness=soundness, planner=planner, transit=transit, **opt)

    # after the partition: the formulas must be smooth on the state box it covers
    check_smooth_on_box([(f"system.f[{i}]", e) for i, e in enumerate(f)]
                        + [(f"system.g[{i}][{j}]", e) for i, r in enumerate(g) for j, e in enumerate(r)],
                        xs, *partition.domain.box_float)

    spec = parse_specification(doc.get("labels"), doc.get("specification"), partition,
                               mission.target if mission is not None else None)
    world = parse_world_table(doc["world"], source=source, n=n, m=m) if "world" in doc else None
    velocity_error = parse_velocity_error(doc.get("world"))
    if world is not None and mission is not None and mission.sysid_dt is not None \
            and world.control_period > mission.sysid_dt * (1 + 1e-9):
        # every identification step holds one input for sysid_dt: it cannot be shorter than a period
        raise ProblemFileError(
            f"world.mujoco.control_period = {world.control_period:g} s is longer than mission.sysid_dt = "
            f"{mission.sysid_dt:g} s, the identification step; both are in seconds (20 ms is 0.02)")
    description = doc.get("description", "")
    if not isinstance(description, str):
        raise ProblemFileError("description: expected a string")
    return Problem(
        name=name,
        state_symbols=xs,
        control_symbols=us,
        f_exprs=f,
        g_exprs=g,
        L_df=L_df,
        L_g=L_g,
        L_dg=L_dg,
        partition=partition,
        control_set=P_u,
        mission=mission,
        description=description,
        source=source,
        raw=dict(doc),
        specification=spec,
        world=world,
        velocity_error=velocity_error,
    )


def load_problem(path: str | Path) -> Problem:
    """Read and validate a problem file (docs/specification.md#section-3).

    Parameters
    ----------
    path : str or Path
        The problem file (TOML).

    Raises
    ------
    ProblemFileError
        The file is missing, not TOML, or malformed (the message names the key).
    """
    p = Path(path)
    if not p.is_file():
        # A bare name ("paper") refers to a shipped problem.
        cand = BUILTIN_DIR / f"{path}.toml"
        if cand.is_file():
            p = cand
        else:
            raise ProblemFileError(f"no problem file at {str(path)!r} (and no shipped problem of that name)")
    try:
        # utf-8-sig: editors on Windows start a UTF-8 file with a byte-order mark, which TOML rejects
        doc = tomllib.loads(p.read_text(encoding="utf-8-sig"))
    except OSError as e:
        raise ProblemFileError(f"{p}: cannot be read ({e.strerror or e})") from e
    except tomllib.TOMLDecodeError as e:
        raise ProblemFileError(f"{p}: not valid TOML ({e})") from e
    except UnicodeDecodeError as e:
        raise ProblemFileError(f"{p}: not a UTF-8 text file") from e
    try:
        return parse_problem(doc, source=str(p))
    except DimensionError as e:
        raise ProblemFileError(f"{p}: {e}") from e
    except PartitionError as e:
        raise ProblemFileError(f"{p}: {e}") from e


def builtin_problem(name: str = "paper") -> Problem:
    """A problem shipped in ``prts_verify/problems/`` (``"paper"``: the paper's Sec. V).

    Parameters
    ----------
    name : str
        Stem of a shipped problem file.
    """
    return load_problem(BUILTIN_DIR / f"{name}.toml")
