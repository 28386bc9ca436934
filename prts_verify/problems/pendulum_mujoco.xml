<!-- A torque-limited pendulum for prts_verify's [world.mujoco] example (pendulum_mujoco.toml).
     A 1 kg point-like bob on a light 1 m rod, hinge damping 0.2 N m s/rad, motor limited to
     +-8 N m: theta'' = -9.81 sin(theta) - 0.2 theta' + u (theta = 0 hanging down). -->
<mujoco model="pendulum">
  <compiler angle="radian"/>
  <option timestep="0.002" integrator="implicitfast" gravity="0 0 -9.81"/>
  <visual><global offwidth="640" offheight="480"/></visual>
  <worldbody>
    <light name="light" pos="0 -2 3" dir="0 0.5 -1"/>
    <camera name="front" pos="0 -3.2 0" xyaxes="1 0 0 0 0 1"/>
    <geom name="floor" type="plane" pos="0 0 -1.4" size="3 3 0.1" rgba="0.8 0.8 0.8 1"/>
    <body name="pole" pos="0 0 0">
      <joint name="hinge" type="hinge" axis="0 -1 0" damping="0.2"/>
      <geom name="rod" type="capsule" fromto="0 0 0 0 0 -1" size="0.02" mass="0.0001" rgba="0.3 0.3 0.3 1"/>
      <geom name="bob" type="sphere" pos="0 0 -1" size="0.06" mass="1" rgba="0.9 0.2 0.2 1"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="motor" joint="hinge" gear="1" ctrllimited="true" ctrlrange="-8 8"/>
  </actuator>
</mujoco>
