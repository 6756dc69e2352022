<!-- A torque-limited pendulum for the learner's "it learns" test
     (tests/learner/ppo_learns_test.cc), written for MuJoCo 2.2.2. The dynamics of the classic
     Gym pendulum: a uniform rod of mass 1 kg and length 1 m hinged at one end
     (I = m l^2 / 3 about the hinge), g = 10 m/s^2,
     a motor of at most 2 N m: gravity's torque reaches m g l / 2 = 5 N m, so the motor cannot
     lift the rod straight from hanging and the policy has to swing it up. Gym clips the speed
     at 8 rad/s; here a small viscous damping (0.1 N m s/rad) bounds it instead: without it a
     motor held at one end of its range spins the rod ever faster (the critic's targets then
     grow without bound over an episode).
     qpos = 0 is upright (the rod points along +z), positive angles rotate about +y. -->
<mujoco model="pendulum">
  <compiler angle="radian" inertiafromgeom="false"/>
  <!-- 100 Hz physics; the test steps 5 times per action (a 20 Hz policy, Gym's dt = 0.05). -->
  <option timestep="0.01" gravity="0 0 -10" integrator="RK4"/>
  <worldbody>
    <body name="pole" pos="0 0 0">
      <joint name="hinge" type="hinge" axis="0 1 0" pos="0 0 0" limited="false" damping="0.1"/>
      <!-- Uniform rod: COM at l / 2, 1/12 m l^2 about the COM, so 1/3 about the hinge. -->
      <inertial pos="0 0 0.5" mass="1" diaginertia="0.0833333 0.0833333 0.0001"/>
      <geom name="rod" type="capsule" fromto="0 0 0 0 0 1" size="0.02" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
  <actuator>
    <!-- ctrl in [-1, 1] (the policy's action, clipped), torque = gear * ctrl in [-2, 2] N m. -->
    <motor name="torque" joint="hinge" gear="2" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
