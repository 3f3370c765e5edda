# The motor map of the HIL VM (emulated CPU, several times slower than the host): the same motors and
# bus as hardware/nufingers/motors.yaml, with the loop and the sensor board at 50 Hz (the VM's loop does
# not hold 100 Hz beside a deployment on the loaded machine, docs/hil.md), and timeouts of 20 cycles
# (400 ms) for the VM's scheduling stalls of tens of ms (the robot's own: 500 Hz, 5 cycles = 10 ms).
# NuFingers motor map: the four joint motors (MIT mode) and the sensor board on one CAN bus.
# Loaded and validated by scape.can.motor_config.load_motor_config. Orders as everywhere:
# motors/actuators [T1_L, T2_L, T1_R, T2_R]; joints [L1, L2, R1, R2].
# Units: rad, rad/s, N m, N m/rad, N m s/rad, m. CAN ids are 11-bit standard ids.
robot: nufingers

bus:
  bitrate: 1000000
  host_id: 0x000            # the id the motors send their replies to (MIT "master id")
  sensor_board:
    joints_id: 0x010        # SENSOR_JOINTS, every cycle
    object_id: 0x011        # SENSOR_OBJECT, every object_divider-th cycle
    object_divider: 5
    rate_hz: 50             # joint frames (SENSOR_JOINTS) per second; the loop needs one per cycle,
                            # so loop.rate_hz (and scape-deploy --rate) must not exceed it

# Scaling ranges of the MIT fields per motor model (they must match the motor firmware).
# protocol: the motor protocol by name (mit, odrive_cansimple; docs/hardware.md).
# reply: "extended" = 8-byte reply with temperature and error code (AK series); "basic" = 6 bytes.
models:
  AK80-9:
    protocol: mit
    position: [-12.5, 12.5]
    velocity: [-50.0, 50.0]
    torque: [-18.0, 18.0]
    kp: [0.0, 500.0]
    kd: [0.0, 5.0]
    reply: extended

# Timing and safety of the hardware loop.
loop:
  rate_hz: 50
  reply_timeout_cycles: 20         # a motor silent this long trips a fault -> exit motor mode on all
  sensor_timeout_cycles: 20        # same for the sensor board's joint frame
  setpoint_timeout_s: 2.0          # no new set-point this long: stiffness -> safe_k, hold position
  safe_k: 0.04                     # stiffness (units of k_max) the watchdog falls back to
  startup_timeout_s: 5.0           # every motor must answer within this time after enter motor mode
  max_torque_feedforward: 0.0      # N m; the position loop uses no feed-forward torque

# One entry per actuator, in actuator order. direction: +1 or -1, motor rad per tendon rad sign;
# zero_offset: motor angle (rad) at tendon displacement 0; tendon_per_motor_rad = pulley radius Rm (m);
# motor_limits: calibrated motor range (rad) - commands are clamped into it, start-up requires it;
# joint: the joint whose encoder the board reports in the same slot, with its limits (rad);
# kp/kd: MIT gains of the stiff motor position loop; velocity_limit: |v| above it is a fault.
motors:
  - name: T1_L
    can_id: 0x001
    model: AK80-9
    direction: 1
    zero_offset: 0.0
    tendon_per_motor_rad: 0.0285
    motor_limits: [-3.0, 3.0]
    joint: L1
    joint_limits: [-1.5, 1.5]
    kp: 100.0
    kd: 1.0
    velocity_limit: 30.0
  - name: T2_L
    can_id: 0x002
    model: AK80-9
    direction: 1
    zero_offset: 0.0
    tendon_per_motor_rad: 0.0285
    motor_limits: [-3.0, 3.0]
    joint: L2
    joint_limits: [-2.5, 0.0]
    kp: 100.0
    kd: 1.0
    velocity_limit: 30.0
  - name: T1_R
    can_id: 0x003
    model: AK80-9
    direction: 1
    zero_offset: 0.0
    tendon_per_motor_rad: 0.0285
    motor_limits: [-3.0, 3.0]
    joint: R1
    joint_limits: [-1.5, 1.5]
    kp: 100.0
    kd: 1.0
    velocity_limit: 30.0
  - name: T2_R
    can_id: 0x004
    model: AK80-9
    direction: 1
    zero_offset: 0.0
    tendon_per_motor_rad: 0.0285
    motor_limits: [-3.0, 3.0]
    joint: R2
    joint_limits: [-2.5, 0.0]
    kp: 100.0
    kd: 1.0
    velocity_limit: 30.0
