<!--
  Unitree G1, 29 DoF, for MuJoCo 2.2.2 with primitive collision geoms only.

  Written for this project from the figures of Unitree's public MJCF g1_29dof.xml
  (unitree_ros / unitree_mujoco, BSD-3-Clause, Copyright Unitree Robotics): the body tree,
  body and joint names, joint order, body offsets and quats, inertials (mass, pos, quat,
  diaginertia), joint axes and ranges are theirs. The rest is ours: no meshes; capsules,
  spheres and a box per foot for collision; armature and effort limits from the public G1
  tracking work (BeyondMimic), hip roll and knee 139 N m; one motor per joint (gear 1, the
  controller writes PD torques to ctrl). See docs/model.md for the differences.

  Collision bits: the floor is contype 1 / conaffinity 1. Robot geoms are contype 0 /
  conaffinity 1 (they touch the floor only), except the shanks and feet: the left ones
  are contype 2 / conaffinity 5 and the right ones contype 4 / conaffinity 3, so they also
  touch the other leg's shank and foot (legs cannot pass through each other). Nothing else
  of the robot collides with itself.
-->
<mujoco model="g1_29dof">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002"/>
  <!-- The solver arena: a fallen robot uses under 5k doubles; the default (about 11 MB per
       mjData) would cost a GB of memory per actor of 64 envs. -->
  <size nconmax="64" njmax="250" nstack="250000"/>

  <default>
    <joint damping="0.05" frictionloss="0.1"/>
    <motor gear="1" ctrllimited="true" forcelimited="true"/>
    <geom condim="3" friction="1 0.005 0.0001" contype="0" conaffinity="1" group="0"
          rgba="0.7 0.7 0.7 1"/>
    <default class="hip_py">
      <joint armature="0.010177520"/>
      <motor ctrlrange="-88 88" forcerange="-88 88"/>
    </default>
    <default class="hip_roll_knee">
      <joint armature="0.025101925"/>
      <motor ctrlrange="-139 139" forcerange="-139 139"/>
    </default>
    <default class="ankle">
      <joint armature="0.00721945"/>
      <motor ctrlrange="-50 50" forcerange="-50 50"/>
    </default>
    <default class="waist_yaw">
      <joint armature="0.010177520"/>
      <motor ctrlrange="-88 88" forcerange="-88 88"/>
    </default>
    <default class="waist_rp">
      <joint armature="0.00721945"/>
      <motor ctrlrange="-50 50" forcerange="-50 50"/>
    </default>
    <default class="arm">
      <joint armature="0.003609725"/>
      <motor ctrlrange="-25 25" forcerange="-25 25"/>
    </default>
    <default class="wrist">
      <joint armature="0.00425" frictionloss="0.05"/>
      <motor ctrlrange="-5 5" forcerange="-5 5"/>
    </default>
    <default class="left_leg">
      <geom contype="2" conaffinity="5"/>
    </default>
    <default class="right_leg">
      <geom contype="4" conaffinity="3"/>
    </default>
  </default>

  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.4 0.6 0.8" rgb2="0 0 0"
             width="512" height="512"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
             width="512" height="512" mark="edge" markrgb="0.8 0.8 0.8"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1"
          conaffinity="1" friction="1 0.005 0.0001" condim="3"/>

    <body name="pelvis" pos="0 0 0.793">
      <inertial pos="0 0 -0.07605" quat="1 0 -0.000399148 0" mass="3.813"
                diaginertia="0.010549 0.0093089 0.0079184"/>
      <freejoint name="floating_base_joint"/>
      <site name="imu" size="0.01" pos="0 0 0"/>
      <geom name="pelvis" type="capsule" fromto="0 -0.05 -0.07 0 0.05 -0.07" size="0.07"
            rgba="0.2 0.2 0.2 1"/>

      <!-- left leg -->
      <body name="left_hip_pitch_link" pos="0 0.064452 -0.1027">
        <inertial pos="0.002741 0.047791 -0.02606" quat="0.954862 0.293964 0.0302556 0.030122"
                  mass="1.35" diaginertia="0.00181517 0.00153422 0.00116212"/>
        <joint name="left_hip_pitch_joint" axis="0 1 0" range="-2.5307 2.8798" class="hip_py"/>
        <geom name="left_hip_pitch" type="capsule" fromto="0 0.02 0 0 0.05 -0.02" size="0.04"
              rgba="0.2 0.2 0.2 1"/>
        <body name="left_hip_roll_link" pos="0 0.052 -0.030465" quat="0.996179 0 -0.0873386 0">
          <inertial pos="0.029812 -0.001045 -0.087934"
                    quat="0.977808 -1.97119e-05 0.205576 -0.0403793" mass="1.52"
                    diaginertia="0.00254986 0.00241169 0.00148755"/>
          <joint name="left_hip_roll_joint" axis="1 0 0" range="-0.5236 2.9671"
                 class="hip_roll_knee"/>
          <geom name="left_hip_roll" type="capsule" fromto="0.02 0 -0.03 0.025 0 -0.1"
                size="0.05"/>
          <body name="left_hip_yaw_link" pos="0.025001 0 -0.12412">
            <inertial pos="-0.057709 -0.010981 -0.15078"
                      quat="0.600598 0.15832 0.223482 0.751181" mass="1.702"
                      diaginertia="0.00776166 0.00717575 0.00160139"/>
            <joint name="left_hip_yaw_joint" axis="0 0 1" range="-2.7576 2.7576" class="hip_py"/>
            <geom name="left_thigh" type="capsule" fromto="-0.01 0 -0.04 -0.065 0 -0.16"
                  size="0.05"/>
            <body name="left_knee_link" pos="-0.078273 0.0021489 -0.17734"
                  quat="0.996179 0 0.0873386 0">
              <inertial pos="0.005457 0.003964 -0.12074"
                        quat="0.923418 -0.0327699 0.0158246 0.382067" mass="1.932"
                        diaginertia="0.0113804 0.0112778 0.00146458"/>
              <joint name="left_knee_joint" axis="0 1 0" range="-0.087267 2.8798"
                     class="hip_roll_knee"/>
              <geom name="left_shank" class="left_leg" type="capsule"
                    fromto="0.01 0 -0.04 0 0 -0.25" size="0.04"/>
              <body name="left_ankle_pitch_link" pos="0 -9.4445e-05 -0.30001">
                <inertial pos="-0.007269 0 0.011137" quat="0.603053 0.369225 0.369225 0.603053"
                          mass="0.074" diaginertia="1.89e-05 1.40805e-05 6.9195e-06"/>
                <joint name="left_ankle_pitch_joint" axis="0 1 0" range="-0.87267 0.5236"
                       class="ankle"/>
                <body name="left_ankle_roll_link" pos="0 0 -0.017558">
                  <inertial pos="0.026505 0 -0.016425"
                            quat="-0.000481092 0.728482 -0.000618967 0.685065" mass="0.608"
                            diaginertia="0.00167218 0.0016161 0.000217621"/>
                  <joint name="left_ankle_roll_joint" axis="1 0 0" range="-0.2618 0.2618"
                         class="ankle"/>
                  <!-- sole at z = -0.035, as Unitree's four contact spheres (r 0.005 at z -0.03) -->
                  <geom name="left_foot" class="left_leg" type="box" pos="0.035 0 -0.025"
                        size="0.1 0.035 0.01" rgba="0.2 0.2 0.2 1"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- right leg -->
      <body name="right_hip_pitch_link" pos="0 -0.064452 -0.1027">
        <inertial pos="0.002741 -0.047791 -0.02606" quat="0.954862 -0.293964 0.0302556 -0.030122"
                  mass="1.35" diaginertia="0.00181517 0.00153422 0.00116212"/>
        <joint name="right_hip_pitch_joint" axis="0 1 0" range="-2.5307 2.8798" class="hip_py"/>
        <geom name="right_hip_pitch" type="capsule" fromto="0 -0.02 0 0 -0.05 -0.02" size="0.04"
              rgba="0.2 0.2 0.2 1"/>
        <body name="right_hip_roll_link" pos="0 -0.052 -0.030465" quat="0.996179 0 -0.0873386 0">
          <inertial pos="0.029812 0.001045 -0.087934"
                    quat="0.977808 1.97119e-05 0.205576 0.0403793" mass="1.52"
                    diaginertia="0.00254986 0.00241169 0.00148755"/>
          <joint name="right_hip_roll_joint" axis="1 0 0" range="-2.9671 0.5236"
                 class="hip_roll_knee"/>
          <geom name="right_hip_roll" type="capsule" fromto="0.02 0 -0.03 0.025 0 -0.1"
                size="0.05"/>
          <body name="right_hip_yaw_link" pos="0.025001 0 -0.12412">
            <inertial pos="-0.057709 0.010981 -0.15078"
                      quat="0.751181 0.223482 0.15832 0.600598" mass="1.702"
                      diaginertia="0.00776166 0.00717575 0.00160139"/>
            <joint name="right_hip_yaw_joint" axis="0 0 1" range="-2.7576 2.7576"
                   class="hip_py"/>
            <geom name="right_thigh" type="capsule" fromto="-0.01 0 -0.04 -0.065 0 -0.16"
                  size="0.05"/>
            <body name="right_knee_link" pos="-0.078273 -0.0021489 -0.17734"
                  quat="0.996179 0 0.0873386 0">
              <inertial pos="0.005457 -0.003964 -0.12074"
                        quat="0.923439 0.0345276 0.0116333 -0.382012" mass="1.932"
                        diaginertia="0.011374 0.0112843 0.00146452"/>
              <joint name="right_knee_joint" axis="0 1 0" range="-0.087267 2.8798"
                     class="hip_roll_knee"/>
              <geom name="right_shank" class="right_leg" type="capsule"
                    fromto="0.01 0 -0.04 0 0 -0.25" size="0.04"/>
              <body name="right_ankle_pitch_link" pos="0 9.4445e-05 -0.30001">
                <inertial pos="-0.007269 0 0.011137" quat="0.603053 0.369225 0.369225 0.603053"
                          mass="0.074" diaginertia="1.89e-05 1.40805e-05 6.9195e-06"/>
                <joint name="right_ankle_pitch_joint" axis="0 1 0" range="-0.87267 0.5236"
                       class="ankle"/>
                <body name="right_ankle_roll_link" pos="0 0 -0.017558">
                  <inertial pos="0.026505 0 -0.016425"
                            quat="0.000481092 0.728482 0.000618967 0.685065" mass="0.608"
                            diaginertia="0.00167218 0.0016161 0.000217621"/>
                  <joint name="right_ankle_roll_joint" axis="1 0 0" range="-0.2618 0.2618"
                         class="ankle"/>
                  <geom name="right_foot" class="right_leg" type="box" pos="0.035 0 -0.025"
                        size="0.1 0.035 0.01" rgba="0.2 0.2 0.2 1"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- waist and upper body -->
      <body name="waist_yaw_link">
        <inertial pos="0.003964 0 0.018769" quat="-0.0178291 0.628464 0.0282471 0.777121"
                  mass="0.244" diaginertia="0.000158561 0.000124229 9.67669e-05"/>
        <joint name="waist_yaw_joint" axis="0 0 1" range="-2.618 2.618" class="waist_yaw"/>
        <body name="waist_roll_link" pos="-0.0039635 0 0.035">
          <inertial pos="0 -0.000236 0.010111" quat="0.99979 0.020492 0 0" mass="0.047"
                    diaginertia="7.515e-06 6.40206e-06 3.98394e-06"/>
          <joint name="waist_roll_joint" axis="1 0 0" range="-0.52 0.52" class="waist_rp"/>
          <site name="secondary_imu" size="0.01" pos="-0.03959 -0.00224 0.13792"/>
          <body name="torso_link" pos="0 0 0.019">
            <inertial pos="0.00331658 0.000261533 0.179856"
                      quat="0.999831 0.000376204 0.0179895 -0.00377704" mass="9.598"
                      diaginertia="0.12407 0.111951 0.0325382"/>
            <joint name="waist_pitch_joint" axis="0 1 0" range="-0.52 0.52" class="waist_rp"/>
            <geom name="abdomen" type="capsule" fromto="0 0 0.04 0 0 0.14" size="0.08"/>
            <geom name="chest" type="capsule" fromto="0 -0.06 0.23 0 0.06 0.23" size="0.09"/>
            <geom name="head" type="sphere" pos="0.01 0 0.4" size="0.07" rgba="0.2 0.2 0.2 1"/>

            <!-- left arm -->
            <body name="left_shoulder_pitch_link" pos="0.0039563 0.10022 0.23778"
                  quat="0.990264 0.139201 1.38722e-05 -9.86868e-05">
              <inertial pos="0 0.035892 -0.011628" quat="0.654152 0.0130458 -0.326267 0.68225"
                        mass="0.718" diaginertia="0.000465864 0.000432842 0.000406394"/>
              <joint name="left_shoulder_pitch_joint" axis="0 1 0" range="-3.0892 2.6704"
                     class="arm"/>
              <geom name="left_shoulder" type="capsule" fromto="-0.025 0.04 -0.01 0.025 0.04 -0.01"
                    size="0.03"/>
              <body name="left_shoulder_roll_link" pos="0 0.038 -0.013831"
                    quat="0.990268 -0.139172 0 0">
                <inertial pos="-0.000227 0.00727 -0.063243"
                          quat="0.701256 -0.0196223 -0.00710317 0.712604" mass="0.643"
                          diaginertia="0.000691311 0.000618011 0.000388977"/>
                <joint name="left_shoulder_roll_joint" axis="1 0 0" range="-1.5882 2.2515"
                       class="arm"/>
                <geom name="left_upper_arm" type="capsule"
                      fromto="-0.004 0.006 -0.03 0 0.006 -0.09" size="0.035"/>
                <body name="left_shoulder_yaw_link" pos="0 0.00624 -0.1032">
                  <inertial pos="0.010773 -0.002949 -0.072009"
                            quat="0.716879 -0.0964829 -0.0679942 0.687134" mass="0.734"
                            diaginertia="0.00106187 0.00103217 0.000400661"/>
                  <joint name="left_shoulder_yaw_joint" axis="0 0 1" range="-2.618 2.618"
                         class="arm"/>
                  <geom name="left_lower_upper_arm" type="capsule"
                        fromto="0 0 -0.01 0.015 0 -0.07" size="0.035"/>
                  <body name="left_elbow_link" pos="0.015783 0 -0.080518">
                    <inertial pos="0.064956 0.004454 -0.010062"
                              quat="0.541765 0.636132 0.388821 0.388129" mass="0.6"
                              diaginertia="0.000443035 0.000421612 0.000259353"/>
                    <joint name="left_elbow_joint" axis="0 1 0" range="-1.0472 2.0944"
                           class="arm"/>
                    <geom name="left_forearm" type="capsule" fromto="0.01 0 -0.005 0.09 0 -0.01"
                          size="0.03"/>
                    <body name="left_wrist_roll_link" pos="0.1 0.00188791 -0.01">
                      <inertial pos="0.0171394 0.000537591 4.8864e-07"
                                quat="0.575338 0.411667 -0.574906 0.411094" mass="0.085445"
                                diaginertia="5.48211e-05 4.96646e-05 3.57798e-05"/>
                      <joint name="left_wrist_roll_joint" axis="1 0 0" range="-1.97222 1.97222"
                             class="arm"/>
                      <body name="left_wrist_pitch_link" pos="0.038 0 0">
                        <inertial pos="0.0229999 -0.00111685 -0.00111658"
                                  quat="0.249998 0.661363 0.293036 0.643608" mass="0.48405"
                                  diaginertia="0.000430353 0.000429873 0.000164648"/>
                        <joint name="left_wrist_pitch_joint" axis="0 1 0"
                               range="-1.61443 1.61443" class="wrist"/>
                        <geom name="left_wrist" type="capsule" fromto="0 0 0 0.035 0 0"
                              size="0.028"/>
                        <body name="left_wrist_yaw_link" pos="0.046 0 0">
                          <inertial pos="0.0708244 0.000191745 0.00161742"
                                    quat="0.510571 0.526295 0.468078 0.493188" mass="0.254576"
                                    diaginertia="0.000646113 0.000559993 0.000147566"/>
                          <joint name="left_wrist_yaw_joint" axis="0 0 1"
                                 range="-1.61443 1.61443" class="wrist"/>
                          <geom name="left_hand" type="capsule" fromto="0.035 0.003 0 0.11 0.003 0"
                                size="0.03" rgba="0.2 0.2 0.2 1"/>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>

            <!-- right arm -->
            <body name="right_shoulder_pitch_link" pos="0.0039563 -0.10021 0.23778"
                  quat="0.990264 -0.139201 1.38722e-05 9.86868e-05">
              <inertial pos="0 -0.035892 -0.011628" quat="0.68225 -0.326267 0.0130458 0.654152"
                        mass="0.718" diaginertia="0.000465864 0.000432842 0.000406394"/>
              <joint name="right_shoulder_pitch_joint" axis="0 1 0" range="-3.0892 2.6704"
                     class="arm"/>
              <geom name="right_shoulder" type="capsule"
                    fromto="-0.025 -0.04 -0.01 0.025 -0.04 -0.01" size="0.03"/>
              <body name="right_shoulder_roll_link" pos="0 -0.038 -0.013831"
                    quat="0.990268 0.139172 0 0">
                <inertial pos="-0.000227 -0.00727 -0.063243"
                          quat="0.712604 -0.00710317 -0.0196223 0.701256" mass="0.643"
                          diaginertia="0.000691311 0.000618011 0.000388977"/>
                <joint name="right_shoulder_roll_joint" axis="1 0 0" range="-2.2515 1.5882"
                       class="arm"/>
                <geom name="right_upper_arm" type="capsule"
                      fromto="-0.004 -0.006 -0.03 0 -0.006 -0.09" size="0.035"/>
                <body name="right_shoulder_yaw_link" pos="0 -0.00624 -0.1032">
                  <inertial pos="0.010773 0.002949 -0.072009"
                            quat="0.687134 -0.0679942 -0.0964829 0.716879" mass="0.734"
                            diaginertia="0.00106187 0.00103217 0.000400661"/>
                  <joint name="right_shoulder_yaw_joint" axis="0 0 1" range="-2.618 2.618"
                         class="arm"/>
                  <geom name="right_lower_upper_arm" type="capsule"
                        fromto="0 0 -0.01 0.015 0 -0.07" size="0.035"/>
                  <body name="right_elbow_link" pos="0.015783 0 -0.080518">
                    <inertial pos="0.064956 -0.004454 -0.010062"
                              quat="0.388129 0.388821 0.636132 0.541765" mass="0.6"
                              diaginertia="0.000443035 0.000421612 0.000259353"/>
                    <joint name="right_elbow_joint" axis="0 1 0" range="-1.0472 2.0944"
                           class="arm"/>
                    <geom name="right_forearm" type="capsule" fromto="0.01 0 -0.005 0.09 0 -0.01"
                          size="0.03"/>
                    <body name="right_wrist_roll_link" pos="0.1 -0.00188791 -0.01">
                      <inertial pos="0.0171394 -0.000537591 4.8864e-07"
                                quat="0.411667 0.575338 -0.411094 0.574906" mass="0.085445"
                                diaginertia="5.48211e-05 4.96646e-05 3.57798e-05"/>
                      <joint name="right_wrist_roll_joint" axis="1 0 0" range="-1.97222 1.97222"
                             class="arm"/>
                      <body name="right_wrist_pitch_link" pos="0.038 0 0">
                        <inertial pos="0.0229999 0.00111685 -0.00111658"
                                  quat="0.643608 0.293036 0.661363 0.249998" mass="0.48405"
                                  diaginertia="0.000430353 0.000429873 0.000164648"/>
                        <joint name="right_wrist_pitch_joint" axis="0 1 0"
                               range="-1.61443 1.61443" class="wrist"/>
                        <geom name="right_wrist" type="capsule" fromto="0 0 0 0.035 0 0"
                              size="0.028"/>
                        <body name="right_wrist_yaw_link" pos="0.046 0 0">
                          <inertial pos="0.0708244 -0.000191745 0.00161742"
                                    quat="0.493188 0.468078 0.526295 0.510571" mass="0.254576"
                                    diaginertia="0.000646113 0.000559993 0.000147566"/>
                          <joint name="right_wrist_yaw_joint" axis="0 0 1"
                                 range="-1.61443 1.61443" class="wrist"/>
                          <geom name="right_hand" type="capsule"
                                fromto="0.035 -0.003 0 0.11 -0.003 0" size="0.03"
                                rgba="0.2 0.2 0.2 1"/>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- one motor per joint, in joint order, named as the joint; ctrl is the joint torque (N m) -->
  <actuator>
    <motor name="left_hip_pitch_joint" joint="left_hip_pitch_joint" class="hip_py"/>
    <motor name="left_hip_roll_joint" joint="left_hip_roll_joint" class="hip_roll_knee"/>
    <motor name="left_hip_yaw_joint" joint="left_hip_yaw_joint" class="hip_py"/>
    <motor name="left_knee_joint" joint="left_knee_joint" class="hip_roll_knee"/>
    <motor name="left_ankle_pitch_joint" joint="left_ankle_pitch_joint" class="ankle"/>
    <motor name="left_ankle_roll_joint" joint="left_ankle_roll_joint" class="ankle"/>
    <motor name="right_hip_pitch_joint" joint="right_hip_pitch_joint" class="hip_py"/>
    <motor name="right_hip_roll_joint" joint="right_hip_roll_joint" class="hip_roll_knee"/>
    <motor name="right_hip_yaw_joint" joint="right_hip_yaw_joint" class="hip_py"/>
    <motor name="right_knee_joint" joint="right_knee_joint" class="hip_roll_knee"/>
    <motor name="right_ankle_pitch_joint" joint="right_ankle_pitch_joint" class="ankle"/>
    <motor name="right_ankle_roll_joint" joint="right_ankle_roll_joint" class="ankle"/>
    <motor name="waist_yaw_joint" joint="waist_yaw_joint" class="waist_yaw"/>
    <motor name="waist_roll_joint" joint="waist_roll_joint" class="waist_rp"/>
    <motor name="waist_pitch_joint" joint="waist_pitch_joint" class="waist_rp"/>
    <motor name="left_shoulder_pitch_joint" joint="left_shoulder_pitch_joint" class="arm"/>
    <motor name="left_shoulder_roll_joint" joint="left_shoulder_roll_joint" class="arm"/>
    <motor name="left_shoulder_yaw_joint" joint="left_shoulder_yaw_joint" class="arm"/>
    <motor name="left_elbow_joint" joint="left_elbow_joint" class="arm"/>
    <motor name="left_wrist_roll_joint" joint="left_wrist_roll_joint" class="arm"/>
    <motor name="left_wrist_pitch_joint" joint="left_wrist_pitch_joint" class="wrist"/>
    <motor name="left_wrist_yaw_joint" joint="left_wrist_yaw_joint" class="wrist"/>
    <motor name="right_shoulder_pitch_joint" joint="right_shoulder_pitch_joint" class="arm"/>
    <motor name="right_shoulder_roll_joint" joint="right_shoulder_roll_joint" class="arm"/>
    <motor name="right_shoulder_yaw_joint" joint="right_shoulder_yaw_joint" class="arm"/>
    <motor name="right_elbow_joint" joint="right_elbow_joint" class="arm"/>
    <motor name="right_wrist_roll_joint" joint="right_wrist_roll_joint" class="arm"/>
    <motor name="right_wrist_pitch_joint" joint="right_wrist_pitch_joint" class="wrist"/>
    <motor name="right_wrist_yaw_joint" joint="right_wrist_yaw_joint" class="wrist"/>
  </actuator>
</mujoco>
