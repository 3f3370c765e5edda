<!-- Chip (paper appendix A.4; the authors' Chip_scape.xml for the scene and the wrist): a hand on a
     3-DoF wrist slides a fragile chip up a 45-degree incline, pressing it with a compliant wrist.

     This file holds the scene and the hand. The chip's four curved parts are meshes built from
     their dimensions and added by scape/tasks/chip/model.py (build_chip_model), with the explicit
     contact pairs; compile the model through that function, not this file alone.

     Frames. The incline's top normal is n = (0, -0.707, 0.707) and its up-slope direction
     t = (0, 0.707, 0.707); its mid-plane is z = y - 0.9 and its top surface 0.01 m above that.
     The mount frame (rotated 135 degrees about x) has local x = world x, local y = n (away from the
     incline), local z = -t (down the incline).

     Hand. The authors' Shadow-hand meshes are replaced by primitive geoms: a forearm, a palm and a
     rigid forefinger ending in the fingertip capsule C_ffdistal (radius 0.0205, half-length 0.012,
     the authors' numbers), which lies along the finger. The forefinger
     points down the incline from the wrist hinge WRJ0, parallel to the incline at q_WRJ0 = 0;
     turning WRJ0 positively lowers the fingertip onto the incline (positive wrist torque =
     pressing). The hinge is 0.0958 m above the incline surface and the fingertip's axis 0.0717 m
     from it, so the fingertip meets the top of the resting chip at q_WRJ0 = 0.55 (3.5 cm above
     it at q_WRJ0 = 0), lying parallel to the incline there. The grip site (the observed fingertip position) is the fingertip's pad,
     the point that faces the incline at q_WRJ0 = 0.55.
     -->
<mujoco model="scape_chip">
  <compiler angle="radian" autolimits="true"/>
  <!-- the authors: timestep 0.002, iterations 20 (pyramidal cones). Elliptic cones with impratio 10
       here: under the pyramidal default the pressed fingertip creeps over the chip -->
  <option timestep="0.002" iterations="20" cone="elliptic" impratio="10"/>
  <size memory="20M"/>

  <default>
    <joint frictionloss="0.001" margin="0.01" limited="true"/>
    <default class="hand">
      <!-- the hand collides only through the explicit fingertip-chip pairs -->
      <geom contype="0" conaffinity="0" rgba="0.85 0.75 0.65 1"/>
    </default>
  </default>

  <visual>
    <global offwidth="1280" offheight="960"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.3 0.35" rgb2="0.3 0.35 0.4"
             width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="8 8"/>
    <material name="incline" rgba="0.55 0.6 0.65 1"/>
    <material name="chip" rgba="0.95 0.8 0.3 1"/>
  </asset>

  <worldbody>
    <light pos="1 0.4 1.2" dir="0 0.4 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="floor" type="plane" pos="1 0.8 -1.11" size="2 2 0.1" material="floor"
          contype="3" conaffinity="3"/>
    <!-- the incline (authors' wall1): top normal (0, -0.707, 0.707) -->
    <geom name="wall1" type="box" pos="1 0.9 0" size="0.3 0.4 0.01"
          quat="0 0 -0.38268343 0.92387953" material="incline" contype="1" conaffinity="1"/>
    <!-- the lip at the foot of the incline (authors' basket/wall0): holds the chip at rest -->
    <body name="basket" pos="1 0.7 -0.15">
      <geom name="wall0" type="box" size="0.3 0.03 0.05" quat="0 0 0.38268343 0.92387953"
            material="incline" contype="3" conaffinity="3"/>
    </body>

    <!-- the wrist: all three bodies share the hinge point as origin -->
    <body name="mount" pos="1.0 0.75703 0.00665" quat="0.38268343 0.92387953 0 0">
      <body name="forearm">
        <inertial pos="0 0 -0.1" mass="0.4" diaginertia="0.002 0.002 0.0005"/>
        <joint name="WRJ2" type="slide" axis="0 0 1" range="-0.5 0.5" damping="35" armature="0.001"/>
        <geom name="forearm" class="hand" type="capsule" fromto="0 0 -0.3 0 0 -0.06" size="0.03"/>
        <body name="wrist">
          <inertial pos="0 0 -0.03" mass="0.3" diaginertia="0.0005 0.0005 0.0003"/>
          <joint name="WRJ1" type="slide" axis="1 0 0" range="-0.5 0.5" damping="35" armature="0.005"/>
          <geom name="wrist" class="hand" type="cylinder" fromto="-0.03 0 0 0.03 0 0" size="0.025"/>
          <body name="palm">
            <inertial pos="0 -0.01 0.04" mass="0.3" diaginertia="0.0004 0.0004 0.0002"/>
            <joint name="WRJ0" type="hinge" axis="1 0 0" range="0 1" damping="1" armature="0.001"/>
            <geom name="palm" class="hand" type="box" pos="0 0 0.012" size="0.04 0.012 0.02"/>
            <!-- the forefinger along local z (down the incline at q = 0); the fingertip capsule
                 lies across it, along the hinge axis -->
            <geom name="C_ffproximal" class="hand" type="capsule" fromto="0 0 0.03 0 0 0.06" size="0.011"/>
            <geom name="C_ffdistal" class="hand" type="capsule" pos="0 0 0.0717"
                  quat="0.96243 -0.27155 0 0" size="0.0205 0.012" condim="4"/>
            <site name="robot0:grip" pos="0 -0.01748 0.08242" size="0.004" rgba="1 0 0 1"/>
          </body>
        </body>
      </body>
    </body>

    <!-- the chip (authors' object0): its origin is the centre of its top face; parts and pairs
         are added by build_chip_model -->
    <body name="object0" pos="1.015 0.75903 -0.06880" quat="0.92387953 0.38268343 0 0">
      <freejoint name="object0:joint"/>
      <!-- ground truth: the authors' objectfrc cylinder (r 0.041, half-height 0.0225), here
           around the chip's upper half, where the fingertip meets it -->
      <site name="objectfrc" type="cylinder" size="0.041 0.0225" rgba="0 0 0 0"/>
    </body>
    <site name="target0" pos="1 0.9 0.1" size="0.02" rgba="0.2 0.8 0.2 0.5"/>
  </worldbody>

  <actuator>
    <position name="A_WRJ2" joint="WRJ2" kp="500" ctrlrange="-0.5 0.5"/>
    <position name="A_WRJ1" joint="WRJ1" kp="500" ctrlrange="-0.5 0.5"/>
    <position name="A_WRJ0" joint="WRJ0" kp="50" ctrlrange="-1 1"/>
  </actuator>

  <sensor>
    <touch name="objectfrc" site="objectfrc"/>
  </sensor>
</mujoco>
