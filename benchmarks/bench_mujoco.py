"""Physics steps per second and real-time factor of the MuJoCo worlds (rover, servo, pendulum MJCF).

Measured in one run, on the same terrain and the same simulated seconds:

- ``batched``: ``run_feedback`` with ``control_dt = 10 ms`` -- Python (policy, drift, end
  checks) once per control period, ``mj_step(nstep=5)`` in between;
- ``per-step`` (the naive baseline): the same ``run_feedback`` with ``control_dt =
  dt_physics``, i.e. Python around every single ``mj_step``; the ratio is printed;
- ``raw``: a bare Python loop of ``mj_step`` with the policy and no end checks at all, the
  ceiling a per-step Python design could reach.

Worlds: the rover (the default robot) and the servo robot, each without and with the paper's
current, and the user-model example (``pendulum_mujoco.xml`` through ``MJCFWorld``).
The target of issue 14 is a real-time factor of at least 100x for the world of a mission.

    PYTHONPATH=. python benchmarks/bench_mujoco.py [--seconds 20] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from prts_verify.envs.mujoco_world import MuJoCoWorld, paper_drift, paper_input_map
from prts_verify.envs.settings import RobotKind, RobotSettings

LO, HI = np.array([-10.0, -10.0]), np.array([10.0, 10.0])
EVERYWHERE = (np.vstack([np.eye(2), -np.eye(2)]), np.full(4, 1e3))


def _circle(x: np.ndarray) -> np.ndarray:
    # A slow circle about the origin: keeps the robot on the terrain for any duration.
    return np.array([-x[1], x[0]]) * 0.3 + np.array([1.0, 0.0])


def _against_current(x: np.ndarray) -> np.ndarray:
    # The same circle in the paper's current: cancel the (known, for benchmarking only) drift.
    return np.linalg.solve(paper_input_map(x), _circle(x) - paper_drift(x))


def bench_world(world: MuJoCoWorld, policy, seconds: float) -> float:
    """Wall time of ``run_feedback`` per ``seconds`` of simulated time.

    A run that ends early (the terrain can stop or divert the rover) is scaled to ``seconds``;
    runs shorter than a quarter of it are an error (too little to time)."""
    world.reset(np.array([3.0, 0.0]))
    t0 = time.perf_counter()
    ro = world.run_feedback(policy, t_max=seconds, region=EVERYWHERE, record_dt=0.1)
    wall = time.perf_counter() - t0
    if ro.duration < 0.25 * seconds:
        raise RuntimeError(f"benchmark run ended early: {ro.reason} at t={ro.t[-1]}")
    return wall * seconds / ro.duration


def bench_naive(world: MuJoCoWorld, policy, seconds: float) -> float:
    """Wall time of a per-physics-step Python loop on the same model (the naive baseline)."""
    import mujoco

    world.reset(np.array([3.0, 0.0]))
    m, d = world._model, world._data
    steps = round(seconds / world.dt_physics)
    t0 = time.perf_counter()
    for _ in range(steps):
        x = np.array(d.qpos[:2])
        world._apply(policy(x))
        mujoco.mj_step(m, d)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--authority", metavar="PNG", default=None,
                    help="instead: measure the control authority of the --drift world on the paper's grid and plot it")
    args = ap.parse_args()
    if args.authority:
        authority_figure(args.authority)
        return
    servo = RobotSettings(kind=RobotKind.SERVO, servo_rate=200.0)
    worlds = {
        "rover": (dict(), _circle),
        "rover + drift": (dict(drift="paper", input_map="paper", robot=RobotSettings(gain=100.0, damping=100.0)),
                          _against_current),
        "servo": (dict(robot=servo), _circle),
        "servo + drift": (dict(drift="paper", input_map="paper", robot=servo), _against_current),
    }
    t0 = time.perf_counter()
    w0 = MuJoCoWorld(LO, HI, seed=0)
    print(f"model build (MJCF generation + compile): {(time.perf_counter() - t0) * 1e3:.1f} ms")
    print(
        f"model: {w0._model.ngeom} geoms ({w0._model.nhfield} hfield tiles), dt_physics={w0.dt_physics} s, "
        f"control_dt={w0.control_dt} s, simulated {args.seconds} s per run, best of {args.repeat}"
    )
    for name, (kw, policy) in worlds.items():
        steps = round(args.seconds / w0.dt_physics)
        batched = MuJoCoWorld(LO, HI, seed=0, **kw)
        per_step = MuJoCoWorld(LO, HI, seed=0, control_dt=w0.dt_physics, **kw)
        fast = min(bench_world(batched, policy, args.seconds) for _ in range(args.repeat))
        slow = min(bench_world(per_step, policy, args.seconds) for _ in range(args.repeat))
        raw = min(bench_naive(batched, policy, args.seconds) for _ in range(args.repeat))
        print(
            f"{name:>16}: batched {steps / fast:8.0f} steps/s (RTF {args.seconds / fast:6.1f}x) | "
            f"per-step {steps / slow:8.0f} steps/s (RTF {args.seconds / slow:6.1f}x) | "
            f"raw {steps / raw:8.0f} steps/s (RTF {args.seconds / raw:6.1f}x) | "
            f"batched / per-step {slow / fast:.2f}x"
        )
    bench_pendulum(args.seconds, args.repeat)


def authority_figure(path: str) -> None:
    """The control-authority figure of docs/mujoco_world.md: the --drift world of the paper's mission."""
    import matplotlib

    matplotlib.use("Agg")
    from prts_verify.envs.probe import control_authority
    from prts_verify.planning.worlds import WorldOptions, _terrain_world
    from prts_verify.problems import builtin_problem
    from prts_verify.viz.terrain import plot_authority

    problem = builtin_problem("paper")
    world, _, _ = _terrain_world(problem, WorldOptions(seed=0, drift=True))
    c = np.arange(-9.5, 10.0, 1.0)
    pts = np.array([[x, y] for y in c for x in c])
    corners = np.array([[a, b] for a in (-5.0, 5.0) for b in (-5.0, 5.0)])
    t0 = time.perf_counter()
    auth = control_authority(world, pts, corners, hold=0.3, average=0.1)
    print(f"authority: {len(pts)} cell centres x {len(corners)} corner commands in {time.perf_counter() - t0:.1f} s")
    for name, n in (("east", (1, 0)), ("west", (-1, 0)), ("north", (0, 1)), ("south", (0, -1))):
        b = auth.best(n).reshape(20, 20)
        blocked_cols = [int(j) for j in range(20) if (b[:, j] < 0).all()]
        print(f"  {name:>5}: {int((b < 0).sum())} cells where no command moves the robot {name}; "
              f"best {b.max():.2f} m/s, worst {b.min():.2f} m/s; columns blocked over their whole height {blocked_cols}")
    fig = plot_authority(auth, (20, 20), (-10, -10), (10, 10),
                         title="--drift world: best velocity any corner of P_u reaches, per cell centre")
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


def bench_pendulum(seconds: float, repeat: int) -> None:
    """The user-model example: a torque-limited pendulum through MJCFWorld.run_feedback."""
    from prts_verify.envs.mjcf_world import MJCFWorld
    from prts_verify.problems import builtin_problem

    p = builtin_problem("pendulum_mujoco")
    w = MJCFWorld(p.world, [-1e3, -1e3], [1e3, 1e3])
    region = (np.array([[1.0, 0.0]]), np.array([1e3]))

    def run() -> float:
        w.reset(np.array([0.3, 0.0]))
        t0 = time.perf_counter()
        w.run_feedback(lambda x: np.array([2.0 * np.sin(3.0 * x[0])]), t_max=seconds, region=region, record_dt=0.1)
        return time.perf_counter() - t0

    best = min(run() for _ in range(repeat))
    steps = round(seconds / w.dt_physics)
    print(f"{'pendulum (MJCF)':>16}: {steps / best:8.0f} steps/s (RTF {seconds / best:6.1f}x), control period {w.control_dt} s")


if __name__ == "__main__":
    main()
