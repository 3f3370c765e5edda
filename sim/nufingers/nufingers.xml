<!-- NuFingers in MuJoCo: two tendon-driven, series-elastic 2-DOF planar fingers rotating a sprung
     object. Kinematics and inertias agree with hardware/nufingers/nufingers.urdf (a test checks the
     fingertip positions and Jacobians against Pinocchio). docs/nufingers_env.md explains every choice.

     Units: m, kg, s, rad, N. Orders: fingers [left, right]; joints [L1, L2, R1, R2];
     actuators [T1_L, T2_L, T1_R, T2_R].

     Series elasticity: each tendon is driven through a spring of stiffness K_T = 1400 N/m by an ideal
     position source (the motor). That spring is the position actuator itself: gear 1/Rm (Rm = 0.0285 m
     motor pulley) makes ctrl the motor angle in rad, and kp = K_T Rm^2 = 1.13715 makes the tendon force
     K_T (ctrl Rm - tendon length). The tendons themselves carry no stiffness. -->
<mujoco model="nufingers">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.81"/>

  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>

  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1"/>
    </default>
    <!-- Only the distal links and the object collide; the fingers do not collide with each other. -->
    <default class="finger_collision">
      <geom type="capsule" size="0.003" contype="2" conaffinity="1" condim="3" friction="1 0.005 0.0001"
            group="3" rgba="0.2 0.2 0.2 0.3"/>
    </default>
    <default class="joint1">
      <joint type="hinge" range="-1.5 1.5" damping="0.05" armature="0.0002"/>
    </default>
    <default class="joint2">
      <joint type="hinge" range="-2.5 0" damping="0.01" armature="0.0001"/>
    </default>
    <!-- kp = 1400 N/m * 0.0285^2 m^2; gear = 1/0.0285 -->
    <default class="series_spring">
      <position kp="1.13715" gear="35.087719298245614" ctrlrange="-3 3"/>
    </default>
  </default>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.85 0.85 0.85" rgb2="0.75 0.75 0.75"
             width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="8 8"/>
  </asset>

  <worldbody>
    <light name="top" pos="0 0 0.6" dir="0 0 -1" directional="true"/>
    <geom name="floor" class="visual" type="plane" size="0.3 0.3 0.01" material="grid"/>
    <camera name="top" pos="0.0 0.0 0.45" xyaxes="0 -1 0 1 0 0"/>

    <!-- Left finger: joint 1 at (0.0873, -0.0635, 0.0434); at q = 0 the finger points along world -x. -->
    <body name="left_link1" pos="0.0873 -0.0635 0.0434">
      <joint name="left_joint1" class="joint1" axis="0 0 1"/>
      <inertial pos="-0.05 0 0" mass="0.0964" diaginertia="4.016667e-06 8.113667e-05 8.354667e-05"/>
      <geom class="visual" type="box" pos="-0.05 0 0" size="0.05 0.01 0.005" rgba="0.8 0.3 0.3 1"/>
      <body name="left_link2" pos="-0.1 0 0">
        <joint name="left_joint2" class="joint2" axis="0 0 1"/>
        <inertial pos="-0.0375 0 0" mass="0.0740" diaginertia="3.083333e-06 3.530417e-05 3.715417e-05"/>
        <geom class="visual" type="box" pos="-0.0375 0 0" size="0.0375 0.006 0.005" rgba="0.9 0.5 0.5 1"/>
        <!-- the capsule's end cap reaches exactly the fingertip frame -->
        <geom name="left_tip_collision" class="finger_collision" fromto="-0.02 0 0 -0.072 0 0"/>
        <site name="left_fingertip" pos="-0.075 0 0" size="0.002"/>
      </body>
    </body>

    <!-- Right finger: mirror image; joint 2 turns about -z. -->
    <body name="right_link1" pos="0.0873 0.0635 0.0434">
      <joint name="right_joint1" class="joint1" axis="0 0 1"/>
      <inertial pos="-0.05 0 0" mass="0.0964" diaginertia="4.016667e-06 8.113667e-05 8.354667e-05"/>
      <geom class="visual" type="box" pos="-0.05 0 0" size="0.05 0.01 0.005" rgba="0.3 0.3 0.8 1"/>
      <body name="right_link2" pos="-0.1 0 0">
        <joint name="right_joint2" class="joint2" axis="0 0 -1"/>
        <inertial pos="-0.0375 0 0" mass="0.0740" diaginertia="3.083333e-06 3.530417e-05 3.715417e-05"/>
        <geom class="visual" type="box" pos="-0.0375 0 0" size="0.0375 0.006 0.005" rgba="0.5 0.5 0.9 1"/>
        <geom name="right_tip_collision" class="finger_collision" fromto="-0.02 0 0 -0.072 0 0"/>
        <site name="right_fingertip" pos="-0.075 0 0" size="0.002"/>
      </body>
    </body>

    <!-- Object base: fixed; domain randomisation moves it along world x (perpendicular to the grasp
         direction y) by changing body_pos. Band anchors sit on it. -->
    <body name="object_base" pos="-0.0327 0 0.0434">
      <geom name="object_base_visual" class="visual" type="cylinder" pos="0 0 -0.03" size="0.03 0.004"
            rgba="0.4 0.4 0.4 1"/>
      <site name="band_anchor_left" pos="0 -0.0216 -0.0564" size="0.002"/>
      <site name="band_anchor_right" pos="0 0.0216 -0.0564" size="0.002"/>
      <!-- The object: a block on a hinge about world z. Its half-width along the grasp direction
           (geom size[1], world y at phi = 0) is randomised at reset. The mass and inertia are
           explicit, so resizing the block does not change them. -->
      <body name="object">
        <joint name="object_hinge" type="hinge" axis="0 0 1" damping="0.001" armature="0"/>
        <inertial pos="0 0 0" mass="0.059" diaginertia="1e-05 1e-05 1e-05"/>
        <geom name="object_block" type="box" size="0.01 0.02 0.01" contype="1" conaffinity="2"
              condim="3" friction="1 0.005 0.0001" rgba="0.9 0.8 0.2 1"/>
        <!-- Touch sensor volume: the block plus a margin, so contact points on its faces are inside. -->
        <site name="object_touch" type="box" size="0.012 0.022 0.012" rgba="0 0 0 0"/>
        <site name="band_attachment" pos="0.02 0 0" size="0.002"/>
        <site name="object_marker" pos="0 0.015 0.0105" size="0.003" rgba="0.1 0.1 0.1 1"/>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- Routing a = R q with c = 0.01575 m: T1_L = c qL1, T2_L = c (qL1 + qL2),
         T1_R = c qR1, T2_R = c (-qR1 + qR2). -->
    <fixed name="T1_L">
      <joint joint="left_joint1" coef="0.01575"/>
    </fixed>
    <fixed name="T2_L">
      <joint joint="left_joint1" coef="0.01575"/>
      <joint joint="left_joint2" coef="0.01575"/>
    </fixed>
    <fixed name="T1_R">
      <joint joint="right_joint1" coef="0.01575"/>
    </fixed>
    <fixed name="T2_R">
      <joint joint="right_joint1" coef="-0.01575"/>
      <joint joint="right_joint2" coef="0.01575"/>
    </fixed>
    <!-- Elastic bands: pull the object back to phi = 0 (rest length = length at qpos0).
         Stiffness randomised at reset, U(0, 100) N/m. -->
    <spatial name="band_left" stiffness="100" rgba="0.2 0.6 0.2 1" width="0.001">
      <site site="band_anchor_left"/>
      <site site="band_attachment"/>
    </spatial>
    <spatial name="band_right" stiffness="100" rgba="0.2 0.6 0.2 1" width="0.001">
      <site site="band_anchor_right"/>
      <site site="band_attachment"/>
    </spatial>
  </tendon>

  <actuator>
    <position name="T1_L" class="series_spring" tendon="T1_L"/>
    <position name="T2_L" class="series_spring" tendon="T2_L"/>
    <position name="T1_R" class="series_spring" tendon="T1_R"/>
    <position name="T2_R" class="series_spring" tendon="T2_R"/>
  </actuator>

  <sensor>
    <touch name="object_touch" site="object_touch"/>
    <jointpos name="object_angle" joint="object_hinge"/>
  </sensor>
</mujoco>
