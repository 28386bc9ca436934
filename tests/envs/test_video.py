"""`prts-verify figures --log DIR --video`: a video of a MuJoCo mission from offscreen frames."""

from __future__ import annotations

import numpy as np
import pytest

from prts_verify.problems.loader import BUILTIN_DIR
from prts_verify.problems.world_table import MuJoCoModelSpec, StateKind, StateSource

pytestmark = pytest.mark.mujoco


def test_no_model_no_video(tmp_path):
    from prts_verify.viz.video import write_video

    res = write_video(tmp_path, tmp_path / "mission")
    assert res.path is None and "no MuJoCo model" in res.reason


@pytest.mark.slow
def test_video_of_a_pendulum_run(tmp_path):
    pytest.importorskip("imageio")
    from prts_verify.envs.mjcf_world import MJCFWorld
    from prts_verify.viz.video import save_video_source, write_video

    spec = MuJoCoModelSpec(BUILTIN_DIR / "pendulum_mujoco.xml",
                           (StateSource(StateKind.QPOS, "hinge"), StateSource(StateKind.QVEL, "hinge")), ("motor",), 0.01)
    w = MJCFWorld(spec, [-4, -4], [4, 4])
    w.reset(np.array([0.0, 1.0]))
    ro = w.run_feedback(lambda x: np.array([0.0]), t_max=1.0, region=(np.zeros((1, 2)), np.ones(1)))
    assert save_video_source(w, ro.t, ro.x, tmp_path)
    res = write_video(tmp_path, tmp_path / "mission", seconds=0.5, fps=10, width=64, height=48)
    if res.path is None:
        assert "backend" in res.reason  # no offscreen OpenGL here: said, not raised
    else:
        assert res.path.suffix in (".mp4", ".gif") and res.path.stat().st_size > 0 and res.frames >= 2
