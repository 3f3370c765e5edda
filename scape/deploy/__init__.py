"""Running a learned policy on the robot: the policies (``policies``), the driver that feeds the C++
loop one set-point per policy step (``driver``) and the robot's clock (``sensor_clock``). The
commands ``scape-deploy`` and ``scape-transfer`` and the HIL tests use them; the C++ loop itself is
``scape._core`` (docs/hardware.md)."""
