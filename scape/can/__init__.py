"""The NuFingers CAN bus from Python: motor map, frame codecs, bus logs, the motor emulator.

The C++ core owns the real-time path (``scape._core``); this package holds everything around it.
"""
from scape.can.motor_config import MotorConfig, MotorConfigError, load_motor_config

__all__ = ["MotorConfig", "MotorConfigError", "load_motor_config"]
