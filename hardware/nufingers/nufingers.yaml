# NuFingers robot configuration for the stiffness controller (scape.tasks.nufingers.robot.load_nufingers).
# Orders: fingers [left, right]; joints [L1, L2, R1, R2]; actuators (tendons) [T1_L, T2_L, T1_R, T2_R];
# task [l_L, theta_L, l_R, theta_R]. Units: m, rad, N/m.
robot: nufingers
urdf: nufingers.urdf                 # relative to this file
joint_names: [left_joint1, left_joint2, right_joint1, right_joint2]
tip_frames: [left_fingertip, right_fingertip]

link_lengths: [0.100, 0.075]         # L1, L2 (m), as in the URDF
joint_pulley_radius: 0.01575         # c (m)
motor_pulley_radius: 0.0285          # Rm (m): motor angle (rad) = tendon displacement (m) / Rm

# Tendon routing a_f = R_f q_f, in units of the joint pulley radius c (R_f = c * matrix below).
tendon_routing:
  left:  [[1.0, 0.0], [1.0, 1.0]]    # T1_L = c q1,  T2_L = c (q1 + q2)
  right: [[1.0, 0.0], [-1.0, 1.0]]   # T1_R = c q1,  T2_R = c (-q1 + q2)

tendon_stiffness: [1400.0, 1400.0, 1400.0, 1400.0]   # series stiffness per tendon (N/m)

joint_limits:                        # rad, [L1, L2, R1, R2]
  lower: [-1.5, -2.5, -1.5, -2.5]
  upper: [1.5, 0.0, 1.5, 0.0]

motor_limits: [-3.0, 3.0]            # motor angle (rad); tendon limit = motor limit * Rm

object_centre_xy: [-0.0327, 0.0]     # world (m)
# Unit grasp axis u per finger (world xy): from the object centre towards the finger at theta = 0.
grasp_axes:
  left: [0.0, -1.0]
  right: [0.0, 1.0]

k_max: 1.0                           # stiffness unit: k = k_max is the passive stiffness
initial_q: [0.537, -1.72, -0.537, -1.72]   # rad
