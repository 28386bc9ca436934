"""Seeded terrain for the MuJoCo world: a bumpy heightmap and piecewise-constant friction.

Pure numpy (no mujoco): the MuJoCo world turns a :class:`Terrain` into MJCF, and the
figures read the same arrays, so what is plotted is exactly what was simulated.

The terrain covers the problem's state box enlarged by a margin, so a robot that leaves the
box is still on the ground (and is reported as having left the domain rather than having
fallen). It is cut into square *tiles*; every tile becomes one MuJoCo ``hfield`` geom with
its own friction coefficient, because MuJoCo gives one friction per geom (paper, Sec. V:
"friction coefficients are specified in the MuJoCo XML"). Adjacent tiles share their
boundary samples, so the surface is continuous across tile seams.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from prts_verify.envs.base import positive_number
from prts_verify.envs.settings import DEFAULT_TERRAIN, TerrainSettings
from prts_verify.errors import DimensionError, NonFiniteError
from prts_verify.numeric import GEOM_TOL, readonly

__all__ = ["Bump", "FrictionPatch", "Terrain", "generate_terrain"]


@dataclass(frozen=True)
class Bump:
    """A Gaussian bump (``height > 0``) or dip (``height < 0``) of the terrain.

    .. math::  h(x) \\mathrel{+}= \\mathrm{height}\\,
               \\exp\\!\\big(-\\|x - \\mathrm{center}\\|^2 / (2\\,\\mathrm{width}^2)\\big)
    """

    center: tuple[float, float]
    height: float
    width: float


@dataclass(frozen=True)
class FrictionPatch:
    """An axis-aligned rectangle ``[lower, upper]`` of friction coefficient ``mu``.

    Tiles whose centre lies in the rectangle take ``mu``; later patches win over earlier ones.
    """

    lower: tuple[float, float]
    upper: tuple[float, float]
    mu: float


@dataclass(frozen=True, eq=False)
class Terrain:
    """A generated terrain: heights on a regular grid and one friction value per tile.

    Attributes
    ----------
    lower, upper : (2,) arrays
        The problem's state box (the domain).
    extent : (4,) array
        ``(x_min, x_max, y_min, y_max)`` of the terrain (domain plus margin).
    xs, ys : 1-D arrays
        Sample coordinates; ``heights[i, j]`` is the height at ``(xs[j], ys[i])``.
    heights : (len(ys), len(xs)) array
        Elevation in metres (row index along ``y``, column along ``x``).
    tile_edges_x, tile_edges_y : 1-D arrays
        Tile boundaries; tile ``(i, j)`` spans ``[tile_edges_x[j], tile_edges_x[j+1]] x
        [tile_edges_y[i], tile_edges_y[i+1]]``.
    friction : (n_tiles_y, n_tiles_x) array
        Sliding friction coefficient of each tile.
    tile_samples : int
        Samples per tile edge (tiles share their boundary samples).
    bumps, patches : tuples
        The bumps and friction patches the terrain was built from.
    """

    lower: np.ndarray
    upper: np.ndarray
    extent: np.ndarray
    xs: np.ndarray
    ys: np.ndarray
    heights: np.ndarray
    tile_edges_x: np.ndarray
    tile_edges_y: np.ndarray
    friction: np.ndarray
    tile_samples: int
    bumps: tuple[Bump, ...]
    patches: tuple[FrictionPatch, ...]

    def tile_heights(self, i: int, j: int) -> np.ndarray:
        """Heights of tile ``(i, j)`` (rows along ``y``), boundary samples included."""
        s = self.tile_samples - 1
        return self.heights[i * s : (i + 1) * s + 1, j * s : (j + 1) * s + 1]

    def height_at(self, x: float, y: float) -> float:
        """Bilinear interpolation of the heightmap at ``(x, y)`` (clamped to the extent).

        MuJoCo triangulates each grid square instead; the two differ by at most the
        curvature times the squared sample spacing, far below the world's fall tolerance.
        """
        xs, ys = self.xs, self.ys
        fx = (min(max(x, xs[0]), xs[-1]) - xs[0]) / (xs[1] - xs[0])
        fy = (min(max(y, ys[0]), ys[-1]) - ys[0]) / (ys[1] - ys[0])
        j = min(int(fx), len(xs) - 2)
        i = min(int(fy), len(ys) - 2)
        tx, ty = fx - j, fy - i
        H = self.heights
        return float(
            (1 - ty) * ((1 - tx) * H[i, j] + tx * H[i, j + 1]) + ty * ((1 - tx) * H[i + 1, j] + tx * H[i + 1, j + 1])
        )

    def friction_at(self, x: float, y: float) -> float:
        """Friction coefficient of the tile containing ``(x, y)`` (clamped to the extent)."""
        j = int(np.clip(np.searchsorted(self.tile_edges_x, x, side="right") - 1, 0, self.friction.shape[1] - 1))
        i = int(np.clip(np.searchsorted(self.tile_edges_y, y, side="right") - 1, 0, self.friction.shape[0] - 1))
        return float(self.friction[i, j])

    def slope_at(self, x: float, y: float) -> np.ndarray:
        """Central-difference gradient of the heightmap at ``(x, y)`` (one sample spacing)."""
        hx = float(self.xs[1] - self.xs[0])
        hy = float(self.ys[1] - self.ys[0])
        return np.array(
            [
                (self.height_at(x + hx, y) - self.height_at(x - hx, y)) / (2 * hx),
                (self.height_at(x, y + hy) - self.height_at(x, y - hy)) / (2 * hy),
            ]
        )


def _box(lower: object, upper: object) -> tuple[np.ndarray, np.ndarray]:
    lo = np.asarray(lower, dtype=np.float64).reshape(-1)
    hi = np.asarray(upper, dtype=np.float64).reshape(-1)
    if lo.shape != (2,) or hi.shape != (2,):
        raise DimensionError(f"terrain: lower and upper must be 2-D points, got shapes {lo.shape}, {hi.shape}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise NonFiniteError(f"terrain: lower/upper must be finite, got {lo.tolist()}, {hi.tolist()}")
    if not np.all(hi > lo):
        raise DimensionError(f"terrain: expected lower < upper in every coordinate, got {lo.tolist()}, {hi.tolist()}")
    return lo, hi


def generate_terrain(
    lower: object,
    upper: object,
    settings: TerrainSettings = DEFAULT_TERRAIN,
    *,
    seed: int = 0,
) -> Terrain:
    """Generate a reproducible bumpy terrain with friction patches over ``[lower, upper]``.

    .. math::  h(x) = \\sum_k a_k \\exp\\!\\big(-\\|x - c_k\\|^2 / (2 \\sigma_k^2)\\big)

    Parameters
    ----------
    lower, upper : (2,) array_like
        The problem's state box.
    settings : TerrainSettings
        Every terrain parameter (:class:`prts_verify.envs.settings.TerrainSettings`).
    seed : int
        Seeds every random choice (bumps and patches); equal seeds give identical terrains.

    Returns
    -------
    Terrain

    Raises
    ------
    DimensionError
        Bad shapes, ``lower >= upper``, non-positive sizes, negative friction.
    NonFiniteError
        Non-finite parameters.
    """
    S = settings
    bump_height, bump_count, bump_width, bumps = S.bump_height, S.bump_count, S.bump_width, S.bumps
    friction_patches, base_friction, friction_range = S.friction_patches, S.base_friction, S.friction_range
    margin, tile_size, tile_samples = S.margin, S.tile_size, S.tile_samples
    lo, hi = _box(lower, upper)
    margin = float(margin)
    if not math.isfinite(margin) or margin < 0:
        raise DimensionError(f"terrain: margin must be a finite number >= 0, got {margin!r}")
    tile_size = positive_number(tile_size, "terrain: tile_size")
    bump_width = positive_number(bump_width, "terrain: bump_width")
    bump_height = float(bump_height)
    if not math.isfinite(bump_height) or bump_height < 0:
        raise DimensionError(f"terrain: bump_height must be finite and >= 0, got {bump_height!r}")
    if int(bump_count) != bump_count or bump_count < 0:
        raise DimensionError(f"terrain: bump_count must be an integer >= 0, got {bump_count!r}")
    if int(tile_samples) != tile_samples or tile_samples < 2:
        raise DimensionError(f"terrain: tile_samples must be an integer >= 2, got {tile_samples!r}")
    f_lo, f_hi = (float(v) for v in friction_range)
    base_friction = float(base_friction)
    for name, v in (("base_friction", base_friction), ("friction_range[0]", f_lo), ("friction_range[1]", f_hi)):
        if not math.isfinite(v) or v < 0:
            raise DimensionError(f"terrain: {name} must be a finite friction coefficient >= 0, got {v!r}")
    if f_hi < f_lo:
        raise DimensionError(f"terrain: friction_range must be (low, high) with low <= high, got {friction_range!r}")

    rng = np.random.default_rng(seed)
    ext_lo, ext_hi = lo - margin, hi + margin
    width = ext_hi - ext_lo
    # The tolerance keeps a quotient like 24.000000000000004 from becoming 25 tiles.
    n_tiles = np.ceil(width / tile_size - GEOM_TOL * np.maximum(1.0, width / tile_size)).astype(int)
    s = int(tile_samples)
    nx, ny = int(n_tiles[0]) * (s - 1) + 1, int(n_tiles[1]) * (s - 1) + 1
    xs = np.linspace(ext_lo[0], ext_hi[0], nx)
    ys = np.linspace(ext_lo[1], ext_hi[1], ny)

    if bumps is None:
        # One RNG stream, drawn in a fixed order (bumps, then patches), so a seed fixes both.
        centers = rng.uniform(ext_lo, ext_hi, size=(int(bump_count), 2))
        amps = rng.uniform(0.3, 1.0, size=int(bump_count)) * bump_height * rng.choice([-1.0, 1.0], size=int(bump_count))
        sig = rng.uniform(0.6, 1.6, size=int(bump_count)) * bump_width
        bump_list = tuple(
            Bump((float(c[0]), float(c[1])), float(a), float(w)) for c, a, w in zip(centers, amps, sig, strict=True)
        )
    else:
        bump_list = tuple(bumps)
    X, Y = np.meshgrid(xs, ys)
    H = np.zeros_like(X)
    for b in bump_list:
        w = positive_number(b.width, "terrain: Bump.width")
        if not math.isfinite(b.height):
            raise NonFiniteError(f"terrain: bump height must be finite, got {b.height!r}")
        H += b.height * np.exp(-((X - b.center[0]) ** 2 + (Y - b.center[1]) ** 2) / (2 * w * w))

    edges_x = np.linspace(ext_lo[0], ext_hi[0], int(n_tiles[0]) + 1)
    edges_y = np.linspace(ext_lo[1], ext_hi[1], int(n_tiles[1]) + 1)
    if isinstance(friction_patches, (int, np.integer)) and not isinstance(friction_patches, bool):
        if friction_patches < 0:
            raise DimensionError(f"terrain: friction_patches must be >= 0, got {friction_patches}")
        patch_list = []
        for _ in range(int(friction_patches)):
            size = rng.integers(2, 7, size=2)  # tiles a side, snapped so patches follow tile seams
            start = np.array([rng.integers(0, max(1, n_tiles[k] - size[k] + 1)) for k in range(2)])
            plo = (float(edges_x[start[0]]), float(edges_y[start[1]]))
            phi = (
                float(edges_x[min(start[0] + size[0], n_tiles[0])]),
                float(edges_y[min(start[1] + size[1], n_tiles[1])]),
            )
            patch_list.append(FrictionPatch(plo, phi, float(rng.uniform(f_lo, f_hi))))
        patch_tuple = tuple(patch_list)
    else:
        patch_tuple = tuple(friction_patches)
    cx = 0.5 * (edges_x[:-1] + edges_x[1:])
    cy = 0.5 * (edges_y[:-1] + edges_y[1:])
    CX, CY = np.meshgrid(cx, cy)
    friction = np.full(CX.shape, base_friction)
    for p in patch_tuple:
        if not math.isfinite(p.mu) or p.mu < 0:
            raise DimensionError(f"terrain: FrictionPatch.mu must be a finite coefficient >= 0, got {p.mu!r}")
        inside = (CX >= p.lower[0]) & (CX <= p.upper[0]) & (CY >= p.lower[1]) & (CY <= p.upper[1])
        friction[inside] = p.mu

    return Terrain(
        lower=readonly(lo.copy()),
        upper=readonly(hi.copy()),
        extent=readonly(np.array([ext_lo[0], ext_hi[0], ext_lo[1], ext_hi[1]])),
        xs=readonly(xs),
        ys=readonly(ys),
        heights=readonly(H),
        tile_edges_x=readonly(edges_x),
        tile_edges_y=readonly(edges_y),
        friction=readonly(friction),
        tile_samples=s,
        bumps=bump_list,
        patches=patch_tuple,
    )
