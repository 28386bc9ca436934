"""Small real numpy control-affine systems for the world tests (duck-typed like
``ControlAffineSystem``: ``n``, ``m``, vectorized ``f(x) -> (..., n)``, ``g(x) -> (..., n, m)``)."""

from __future__ import annotations

import numpy as np
import scipy.linalg


class PaperSystem:
    """The paper's example (Sec. V): sinusoidal drift, state-dependent input matrix."""

    n, m = 2, 2

    def f(self, x):
        x = np.asarray(x, dtype=float)
        x1, x2 = x[..., 0], x[..., 1]
        return np.stack(
            [-0.5 * np.sin(0.1 * x1 - 0.2 * x2) - 4.5, -0.2 * np.sin(0.3 * x1 - 0.1 * x2) - 4.5], axis=-1
        )

    def g(self, x):
        x = np.asarray(x, dtype=float)
        x1, x2 = x[..., 0], x[..., 1]
        row1 = np.stack([1 + 0.02 * x1, 0.02 * x2], axis=-1)
        row2 = np.stack([-0.02 * x1, 1 - 0.02 * x2], axis=-1)
        return np.stack([row1, row2], axis=-2)


class Pendulum:
    """A damped pendulum with torque input: x1' = x2, x2' = -sin(x1) - 0.1 x2 + u."""

    n, m = 2, 1

    def f(self, x):
        x = np.asarray(x, dtype=float)
        return np.stack([x[..., 1], -np.sin(x[..., 0]) - 0.1 * x[..., 1]], axis=-1)

    def g(self, x):
        x = np.asarray(x, dtype=float)
        return np.broadcast_to(np.array([[0.0], [1.0]]), (*x.shape[:-1], 2, 1)).copy()


class Linear:
    """x' = A x + B u, with the closed-form solution under constant u (an exact oracle)."""

    def __init__(self, A, B):
        self.A, self.B = np.asarray(A, float), np.asarray(B, float)
        self.n, self.m = self.B.shape

    def f(self, x):
        return np.asarray(x, float) @ self.A.T

    def g(self, x):
        x = np.asarray(x, float)
        return np.broadcast_to(self.B, (*x.shape[:-1], self.n, self.m)).copy()

    def solution(self, x0, u, t):
        """x(t) = e^{At} x0 + int_0^t e^{As} ds B u, via the augmented-matrix exponential."""
        n, m = self.n, self.m
        M = np.zeros((n + m, n + m))
        M[:n, :n], M[:n, n:] = self.A, self.B
        E = scipy.linalg.expm(M * t)
        return E[:n, :n] @ np.asarray(x0, float) + E[:n, n:] @ np.asarray(u, float)


class BlowUp:
    """x' = x^2 + u: from x0 = 1 with u = 0 the solution 1/(1 - t) blows up at t = 1."""

    n, m = 1, 1

    def f(self, x):
        x = np.asarray(x, float)
        return x**2

    def g(self, x):
        x = np.asarray(x, float)
        return np.ones((*x.shape[:-1], 1, 1))


class NaNBeyond:
    """x' = 1 + u while x < 2, NaN beyond: a model that stops being finite."""

    n, m = 1, 1

    def f(self, x):
        x = np.asarray(x, float)
        return np.where(x < 2.0, 1.0, np.nan)

    def g(self, x):
        x = np.asarray(x, float)
        return np.ones((*x.shape[:-1], 1, 1))
