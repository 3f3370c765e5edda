<?xml version="1.0"?>
<!-- NuFingers: two tendon-driven 2-DOF planar fingers in a horizontal plane (world z up).
     Link lengths L1 = 0.100 m, L2 = 0.075 m; fingertip frames at the end of link 2.
     Joint 2 turns about +z on the left finger and about -z on the right finger, so that in the planar
     frame of each finger (x = world +y, y = world -x, origin at joint 1) the tips are
       P_L = (-L1 sin q1 - L2 sin(q1 + q2), L1 cos q1 + L2 cos(q1 + q2))
       P_R = (-L1 sin q1 - L2 sin(q1 - q2), L1 cos q1 + L2 cos(q1 - q2)).
     Tendons, motors and their stiffness are in nufingers.yaml. -->
<robot name="nufingers">
  <link name="base_link"/>

  <!-- left finger: joint 1 at world (0.0873, -0.0635, 0.0434), pointing along world -x at q = 0 -->
  <joint name="left_joint1" type="revolute">
    <parent link="base_link"/>
    <child link="left_link1"/>
    <origin xyz="0.0873 -0.0635 0.0434" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="5.0" velocity="20.0"/>
  </joint>
  <link name="left_link1">
    <inertial>
      <origin xyz="-0.05 0 0" rpy="0 0 0"/>
      <mass value="0.0964"/>
      <inertia ixx="4.016667e-06" ixy="0" ixz="0" iyy="8.113667e-05" iyz="0" izz="8.354667e-05"/>
    </inertial>
    <visual>
      <origin xyz="-0.05 0 0" rpy="0 0 0"/>
      <geometry><box size="0.1 0.02 0.01"/></geometry>
      <material name="left_link1_colour"><color rgba="0.8 0.3 0.3 1"/></material>
    </visual>
  </link>
  <joint name="left_joint2" type="revolute">
    <parent link="left_link1"/>
    <child link="left_link2"/>
    <origin xyz="-0.1 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="0.0" effort="5.0" velocity="20.0"/>
  </joint>
  <link name="left_link2">
    <inertial>
      <origin xyz="-0.0375 0 0" rpy="0 0 0"/>
      <mass value="0.0740"/>
      <inertia ixx="3.083333e-06" ixy="0" ixz="0" iyy="3.530417e-05" iyz="0" izz="3.715417e-05"/>
    </inertial>
    <visual>
      <origin xyz="-0.0375 0 0" rpy="0 0 0"/>
      <geometry><box size="0.075 0.02 0.01"/></geometry>
      <material name="left_link2_colour"><color rgba="0.9 0.5 0.5 1"/></material>
    </visual>
    <collision>
      <origin xyz="-0.0375 0 0" rpy="0 0 0"/>
      <geometry><box size="0.075 0.02 0.01"/></geometry>
    </collision>
  </link>
  <joint name="left_fingertip_joint" type="fixed">
    <parent link="left_link2"/>
    <child link="left_fingertip"/>
    <origin xyz="-0.075 0 0" rpy="0 0 0"/>
  </joint>
  <link name="left_fingertip"/>

  <!-- right finger: joint 1 at world (0.0873, 0.0635, 0.0434), pointing along world -x at q = 0 -->
  <joint name="right_joint1" type="revolute">
    <parent link="base_link"/>
    <child link="right_link1"/>
    <origin xyz="0.0873 0.0635 0.0434" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="5.0" velocity="20.0"/>
  </joint>
  <link name="right_link1">
    <inertial>
      <origin xyz="-0.05 0 0" rpy="0 0 0"/>
      <mass value="0.0964"/>
      <inertia ixx="4.016667e-06" ixy="0" ixz="0" iyy="8.113667e-05" iyz="0" izz="8.354667e-05"/>
    </inertial>
    <visual>
      <origin xyz="-0.05 0 0" rpy="0 0 0"/>
      <geometry><box size="0.1 0.02 0.01"/></geometry>
      <material name="right_link1_colour"><color rgba="0.3 0.3 0.8 1"/></material>
    </visual>
  </link>
  <joint name="right_joint2" type="revolute">
    <parent link="right_link1"/>
    <child link="right_link2"/>
    <origin xyz="-0.1 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-2.5" upper="0.0" effort="5.0" velocity="20.0"/>
  </joint>
  <link name="right_link2">
    <inertial>
      <origin xyz="-0.0375 0 0" rpy="0 0 0"/>
      <mass value="0.0740"/>
      <inertia ixx="3.083333e-06" ixy="0" ixz="0" iyy="3.530417e-05" iyz="0" izz="3.715417e-05"/>
    </inertial>
    <visual>
      <origin xyz="-0.0375 0 0" rpy="0 0 0"/>
      <geometry><box size="0.075 0.02 0.01"/></geometry>
      <material name="right_link2_colour"><color rgba="0.5 0.5 0.9 1"/></material>
    </visual>
    <collision>
      <origin xyz="-0.0375 0 0" rpy="0 0 0"/>
      <geometry><box size="0.075 0.02 0.01"/></geometry>
    </collision>
  </link>
  <joint name="right_fingertip_joint" type="fixed">
    <parent link="right_link2"/>
    <child link="right_fingertip"/>
    <origin xyz="-0.075 0 0" rpy="0 0 0"/>
  </joint>
  <link name="right_fingertip"/>

</robot>
