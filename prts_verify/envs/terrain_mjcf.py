"""The terrain world's MJCF: height fields per friction tile, the robot body and its actuators.

Apart from the physics (:mod:`prts_verify.envs.mujoco_world`, which compiles and steps it): this
module only writes text and imports no mujoco, so the model a log keeps can be read, diffed and
rebuilt without a simulator.
"""

from __future__ import annotations

import numpy as np

from prts_verify.envs.settings import RobotKind, RobotSettings
from prts_verify.envs.terrain import Terrain

__all__ = ["GRAVITY", "terrain_mjcf"]

#: Standard gravity used in the model (m/s^2).
GRAVITY = 9.81

#: Friction colour scale of the MJCF terrain texture never below this, so a frictionless
#: world still gets a finite shade.
_MIN_FRICTION_SHADE = 1e-3

# Public lower-case names -> MJCF spellings.
_INTEGRATORS = {"euler": "Euler", "implicit": "implicit", "implicitfast": "implicitfast", "rk4": "RK4"}


def _fmt(v: float) -> str:
    return repr(float(v))


def terrain_mjcf(terrain: Terrain, robot: RobotSettings, *, radius: float, mass: float, dt: float,
                 integrator: str) -> str:
    """The MJCF of a terrain world; self-contained, so the model's text reproduces it.

    Parameters
    ----------
    terrain : Terrain
        The generated terrain (:func:`prts_verify.envs.terrain.generate_terrain`): one height
        field per friction tile.
    robot : RobotSettings
        The robot: a rover's motors against joint damping, or a velocity servo.
    radius, mass : float
        The robot sphere's radius (m) and mass (kg).
    dt : float
        The physics time step (s).
    integrator : str
        One of ``euler``, ``implicit``, ``implicitfast``, ``rk4``.
    """
    T = terrain
    ex = T.tile_edges_x
    ey = T.tile_edges_y
    fmax = max(float(T.friction.max()), _MIN_FRICTION_SHADE)
    assets: list[str] = []
    geoms: list[str] = []
    for i in range(len(ey) - 1):
        for j in range(len(ex) - 1):
            Ht = T.tile_heights(i, j)
            zmin, zmax = float(Ht.min()), float(Ht.max())
            span = zmax - zmin
            # MuJoCo normalises elevation data to [0, 1] and scales it by size[2]; giving
            # each tile its own span and base reproduces the global heights exactly.
            # MJCF lists the +y row first, so the rows are flipped.
            if span > 0:
                elev = ((Ht[::-1] - zmin) / span).ravel()
                zsize = span
            else:
                elev = np.zeros(Ht.size)
                zsize = 1.0
            hx, hy = 0.5 * (ex[j + 1] - ex[j]), 0.5 * (ey[i + 1] - ey[i])
            nrow, ncol = Ht.shape
            assets.append(
                f'<hfield name="hf_{i}_{j}" nrow="{nrow}" ncol="{ncol}" '
                f'size="{_fmt(hx)} {_fmt(hy)} {_fmt(zsize)} 1.0" '
                f'elevation="{" ".join(_fmt(v) for v in elev)}"/>'
            )
            mu = float(T.friction[i, j])
            shade = 0.35 + 0.5 * (mu / fmax)  # darker tiles are slipperier, as in the figures
            geoms.append(
                f'<geom name="tile_{i}_{j}" type="hfield" hfield="hf_{i}_{j}" '
                f'pos="{_fmt(ex[j] + hx)} {_fmt(ey[i] + hy)} {_fmt(zmin)}" '
                f'friction="{_fmt(mu)} 0.005 0.0001" rgba="{shade:.3f} {0.8 * shade:.3f} 0.45 1"/>'
            )
    R = robot
    if R.kind is RobotKind.ROVER:
        # Motors: ctrl is the force in units of the gain (the command clipped to u_max is
        # applied in Python, after the input map); the joints' damping is the viscous
        # resistance that turns a force into a speed.
        damping = R.damping
        actuators = "\n    ".join(
            f'<motor name="f{a}" joint="j{a}" gear="{_fmt(R.gain)}"/>' for a in ("x", "y")
        )
    else:
        damping = 0.0
        kv = R.servo_rate * R.mass
        actuators = "\n    ".join(f'<velocity name="v{a}" joint="j{a}" kv="{_fmt(kv)}"/>' for a in ("x", "y"))
    r = radius
    span = float(max(T.extent[1] - T.extent[0], T.extent[3] - T.extent[2]))
    cx, cy = 0.5 * (T.extent[0] + T.extent[1]), 0.5 * (T.extent[2] + T.extent[3])
    return f"""<mujoco model="prts_terrain">
  <compiler angle="radian"/>
  <option timestep="{_fmt(dt)}" integrator="{_INTEGRATORS[integrator]}" cone="elliptic" gravity="0 0 {-GRAVITY}"/>
  <visual><global offwidth="1280" offheight="960"/><map zfar="{_fmt(10 * span)}"/></visual>
  <asset>
    {chr(10).join("    " + a for a in assets).strip()}
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 {_fmt(span)}" dir="0 0 -1" directional="true"/>
    <!-- a floor below the terrain: a robot driven off the edge lands ("fell"), never falls forever -->
    <geom name="abyss" type="plane" pos="{_fmt(cx)} {_fmt(cy)} {_fmt(float(T.heights.min()) - 2.0)}" size="{_fmt(2 * span)} {_fmt(2 * span)} 1" rgba="0.2 0.2 0.2 1"/>
    <camera name="overview" pos="{_fmt(cx)} {_fmt(cy - 0.75 * span)} {_fmt(0.75 * span)}" xyaxes="1 0 0 0 0.7071 0.7071"/>
    {chr(10).join("    " + g for g in geoms).strip()}
    <body name="robot" pos="0 0 0">
      <joint name="jx" type="slide" axis="1 0 0" damping="{_fmt(damping)}"/>
      <joint name="jy" type="slide" axis="0 1 0" damping="{_fmt(damping)}"/>
      <joint name="jz" type="slide" axis="0 0 1"/>
      <!-- zero friction on the robot: contacts take the larger coefficient, i.e. the tile's -->
      <geom name="robot" type="sphere" size="{_fmt(r)}" mass="{_fmt(mass)}" friction="0 0 0"
            rgba="0.9 0.2 0.2 1"/>
      <!-- a visual marker only (no mass, no contact), so that videos of a 24 m scene show the robot -->
      <geom name="marker" type="sphere" size="{_fmt(3 * r)}" mass="0" contype="0" conaffinity="0" rgba="1 0.15 0.1 0.5"/>
    </body>
  </worldbody>
  <actuator>
    {actuators}
  </actuator>
</mujoco>
"""
