"""Terrain figures: files are written and the axes hold the expected artists (not pixels)."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.image import AxesImage
from matplotlib.patches import Rectangle

from prts_verify.envs.mujoco_world import MuJoCoWorld
from prts_verify.envs.settings import TerrainSettings
from prts_verify.envs.terrain import FrictionPatch
from prts_verify.errors import DimensionError
from prts_verify.viz.terrain import FrameResult, plot_terrain, render_frame, save_terrain_figure


@pytest.fixture(scope="module")
def world():
    return MuJoCoWorld(
        [-10, -10],
        [10, 10],
        seed=4,
        terrain=TerrainSettings(friction_patches=(FrictionPatch((-6, 2), (-2, 7), 0.8), FrictionPatch((3, -8), (7, -4), 0.1))),
    )


def test_plot_has_heightmap_patches_trajectory_and_markers(world):
    X = np.linspace([8.5, -8.5], [-8.5, 8.5], 30)
    fig = plot_terrain(world, X, start=X[0], target=X[-1], grid_shape=(20, 20))
    ax = fig.axes[0]
    assert any(isinstance(im, AxesImage) for im in ax.get_images())
    hatched = [p for p in ax.patches if isinstance(p, Rectangle) and p.get_hatch() == "//"]
    assert len(hatched) == 2
    texts = {t.get_text() for t in ax.texts}
    assert {"μ=0.80", "μ=0.10"} <= texts
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    np.testing.assert_allclose(lines["trajectory"].get_xydata(), X)
    assert lines["start"].get_color() == "tab:green"
    assert lines["target"].get_color() == "tab:purple"
    np.testing.assert_allclose(lines["target"].get_xydata()[0], [-8.5, 8.5])
    assert ax.get_xlim() == (-10.0, 10.0) and ax.get_ylim() == (-10.0, 10.0)
    assert "x_1" in ax.get_xlabel() and "x_2" in ax.get_ylabel()


def test_save_writes_png_and_pdf(world, tmp_path):
    png, pdf = save_terrain_figure(
        world, tmp_path / "fig2.png", np.zeros((2, 2)), start=(0, 0), target=(1, 1)
    )
    assert png.suffix == ".png" and pdf.suffix == ".pdf"
    assert png.read_bytes()[:4] == b"\x89PNG" and pdf.read_bytes()[:4] == b"%PDF"


def test_bad_trajectory_shape_is_typed_error(world):
    with pytest.raises(DimensionError, match="trajectory"):
        plot_terrain(world, np.zeros((5, 3)))
    with pytest.raises(DimensionError, match="start"):
        plot_terrain(world, start=(1, 2, 3))


def test_render_frame_writes_png_or_says_why(world, tmp_path):
    world.reset(np.zeros(2))
    res = render_frame(world, tmp_path / "frame.png", width=80, height=60)
    assert isinstance(res, FrameResult)
    if res.path is None:
        assert res.reason
    else:
        assert res.path.exists() and res.path.read_bytes()[:4] == b"\x89PNG"


def test_render_frame_without_render_method_returns_reason(tmp_path):
    res = render_frame(object(), tmp_path / "x.png")
    assert res.path is None and "render" in res.reason
