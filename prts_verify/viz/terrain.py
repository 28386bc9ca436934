"""Terrain figures for the MuJoCo world (paper Fig. 2 style) and offscreen frames.

The world is read only through ``world.terrain_info()`` and ``world.render()`` -- this module
never imports mujoco, and nothing below viz imports this module.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.colors import LightSource, Normalize
from matplotlib.figure import Figure
from matplotlib.image import imsave
from matplotlib.patches import Rectangle

from prts_verify.errors import DimensionError, NonFiniteError

__all__ = ["FrameResult", "plot_authority", "plot_terrain", "save_terrain_figure", "render_frame"]

START_COLOR = "tab:green"
TARGET_COLOR = "tab:purple"


#: Colour-scale floor (m/s) of the control-authority panels: a panel of zeros still gets a
#: valid symmetric norm.
_MIN_SPEED_SCALE = 1e-9


@dataclass(frozen=True)
class FrameResult:
    """Outcome of :func:`render_frame`: ``path`` is ``None`` when rendering was unavailable."""

    path: Path | None
    backend: str | None
    reason: str


def _info(world_or_info: object):
    return world_or_info.terrain_info() if hasattr(world_or_info, "terrain_info") else world_or_info


def _point(p: object, name: str) -> np.ndarray:
    arr = np.asarray(p, dtype=np.float64).reshape(-1)
    if arr.shape != (2,):
        raise DimensionError(f"plot_terrain: {name} must be a 2-D point, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"plot_terrain: {name} must be finite, got {arr.tolist()}")
    return arr


def plot_terrain(
    world_or_info: object,
    x: object | None = None,
    *,
    start: object | None = None,
    target: object | None = None,
    grid_shape: tuple[int, int] | None = None,
    show_margin: bool = False,
    title: str | None = None,
    ax=None,
) -> Figure:
    """Draw a trajectory over the shaded heightmap with the friction patches marked.

    Parameters
    ----------
    world_or_info : MuJoCoWorld or TerrainInfo
        Anything with ``terrain_info()``, or the info itself.
    x : (k, 2) array_like, optional
        Trajectory in state units (metres).
    start, target : (2,) array_like, optional
        Drawn as a green circle and a purple star (paper Fig. 2).
    grid_shape : (int, int), optional
        Draw the partition grid of the state box.
    show_margin : bool
        Show the terrain beyond the state box (default: the state box only).
    ax : matplotlib Axes, optional
        Draw into it; a new figure is created otherwise.
    title : str, optional
        Axes title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    info = _info(world_or_info)
    if ax is None:
        fig = Figure(figsize=(6.4, 5.6))
        ax = fig.add_subplot(1, 1, 1)
    else:
        fig = ax.figure
    ext = [float(v) for v in info.extent]
    # Hill shading shows bumps as relief; the colour map carries the height itself.
    shade = LightSource(azdeg=315, altdeg=45).shade(
        np.asarray(info.heights), cmap=_cmap("gist_earth"), vert_exag=4.0, blend_mode="soft"
    )
    ax.imshow(shade, origin="lower", extent=ext, interpolation="bilinear", zorder=0)
    heights = np.asarray(info.heights)
    sm = ScalarMappable(norm=Normalize(float(heights.min()), float(heights.max())), cmap=_cmap("gist_earth"))
    fig.colorbar(sm, ax=ax, label="terrain height [m]", shrink=0.8)
    for p in info.patches:
        (x0, y0), (x1, y1) = p.lower, p.upper
        ax.add_patch(
            Rectangle(
                (x0, y0),
                x1 - x0,
                y1 - y0,
                fill=False,
                hatch="//",
                edgecolor="white",
                linewidth=1.2,
                zorder=2,
                label="friction patch",
            )
        )
        ax.text(
            0.5 * (x0 + x1),
            0.5 * (y0 + y1),
            f"μ={p.mu:.2f}",
            color="white",
            ha="center",
            va="center",
            fontsize=8,
            zorder=3,
        )
    lo, hi = np.asarray(info.lower), np.asarray(info.upper)
    ax.add_patch(Rectangle(tuple(lo), *(hi - lo), fill=False, edgecolor="black", linewidth=1.5, zorder=2))
    if grid_shape is not None:
        for k, axis_lines in ((0, ax.vlines), (1, ax.hlines)):
            other = 1 - k
            for v in np.linspace(lo[k], hi[k], int(grid_shape[k]) + 1):
                axis_lines(v, lo[other], hi[other], colors="black", linewidth=0.3, alpha=0.5, zorder=1)
    if x is not None:
        X = np.asarray(x, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != 2:
            raise DimensionError(f"plot_terrain: trajectory must have shape (k, 2), got {X.shape}")
        ax.plot(X[:, 0], X[:, 1], color="red", linewidth=1.8, zorder=4, label="trajectory")
    if start is not None:
        s = _point(start, "start")
        ax.plot(*s, "o", color=START_COLOR, markersize=10, markeredgecolor="black", zorder=5, label="start")
    if target is not None:
        t = _point(target, "target")
        ax.plot(*t, "*", color=TARGET_COLOR, markersize=15, markeredgecolor="black", zorder=5, label="target")
    if show_margin:
        ax.set_xlim(ext[0], ext[1])
        ax.set_ylim(ext[2], ext[3])
    else:
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel(r"$x_1$ [m]")
    ax.set_ylabel(r"$x_2$ [m]")
    ax.set_aspect("equal")
    if title:
        ax.set_title(title)
    handles, labels = ax.get_legend_handles_labels()
    uniq = dict(zip(labels, handles))
    if uniq:
        ax.legend(uniq.values(), uniq.keys(), loc="upper right", fontsize=8, framealpha=0.8)
    return fig


def _cmap(name: str):
    from matplotlib import colormaps

    return colormaps[name]


def save_terrain_figure(
    world_or_info: object, path: str | Path, x: object | None = None, **kwargs
) -> tuple[Path, Path]:
    """Draw :func:`plot_terrain` and write it as PNG and PDF next to ``path`` (suffix ignored).

    Parameters
    ----------
    world_or_info : MuJoCoWorld or TerrainInfo
        As in :func:`plot_terrain`.
    path : str or Path
        Output path (suffix replaced by .png and .pdf).
    x : (k, 2) array_like, optional
        Trajectory.
    **kwargs
        Passed to :func:`plot_terrain`.

    Returns
    -------
    (Path, Path)
        The PNG and the PDF written.
    """
    base = Path(path)
    base = base.with_suffix("") if base.suffix in (".png", ".pdf") else base
    base.parent.mkdir(parents=True, exist_ok=True)
    fig = plot_terrain(world_or_info, x, **kwargs)
    png, pdf = base.with_suffix(".png"), base.with_suffix(".pdf")
    fig.savefig(png, dpi=150, bbox_inches="tight")
    fig.savefig(pdf, bbox_inches="tight")
    return png, pdf


def render_frame(world: object, path: str | Path, *, width: int = 640, height: int = 480) -> FrameResult:
    """Render the world's current scene offscreen to a PNG, if an OpenGL backend is available.

    Tries ``MUJOCO_GL=egl`` then ``osmesa`` (see ``MuJoCoWorld.render``). Never raises
    because rendering is unavailable: the result then has ``path=None`` and the reason.

    Parameters
    ----------
    width, height : int
        Image size in pixels.
    """
    render = getattr(world, "render", None)
    if render is None:
        return FrameResult(path=None, backend=None, reason=f"{type(world).__name__} has no render() method")
    res = render(width=width, height=height)
    if res.image is None:
        return FrameResult(path=None, backend=None, reason=res.reason)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    imsave(out.with_suffix(".png"), res.image)
    return FrameResult(path=out.with_suffix(".png"), backend=res.backend, reason="ok")


def plot_authority(authority: object, shape: tuple[int, int], lower: object, upper: object, *,
                   title: str = "control authority") -> Figure:
    """Map the measured control authority (:class:`prts_verify.envs.probe.Authority`) on a grid.

    Four panels: for each direction ``+x1, -x1, +x2, -x2`` the largest velocity component
    along it that any corner command of ``P_u`` reaches from rest at each cell centre. Red
    cells (negative) are cells where no admissible command moves the state that way: there
    the state cannot be held, and every identification drifts out.

    Parameters
    ----------
    authority : Authority
        The measurement.
    shape : (int, int)
        Grid of the measured points (x1 count, x2 count).
    lower, upper : (2,) array_like
        The box the grid covers.
    title : str
        Figure title.
    """
    lo = np.asarray(lower, dtype=float)
    hi = np.asarray(upper, dtype=float)
    fig = Figure(figsize=(11, 3.2), constrained_layout=True)
    dirs = (("+x1 (east)", (1, 0)), ("-x1 (west)", (-1, 0)), ("+x2 (north)", (0, 1)), ("-x2 (south)", (0, -1)))
    vals = [authority.best(n).reshape(shape[1], shape[0]) for _, n in dirs]  # points listed row by row (x2 outer)
    axes = fig.subplots(1, 4)
    for ax, (name, _), v in zip(axes, dirs, vals):
        # one symmetric scale per panel: margins of a few tenths matter next to speeds of ten
        vmax = max(float(np.max(np.abs(v))), _MIN_SPEED_SCALE)
        im = ax.imshow(v, origin="lower", extent=(lo[0], hi[0], lo[1], hi[1]), cmap="RdBu", norm=Normalize(-vmax, vmax))
        ax.set_title(f"{name}: {int(np.sum(v < 0))} cells < 0", fontsize=9)
        ax.set_xlabel("x1 [m]")
        fig.colorbar(im, ax=ax, shrink=0.8, label="m/s")
    axes[0].set_ylabel("x2 [m]")
    fig.suptitle(title, fontsize=10)
    return fig
