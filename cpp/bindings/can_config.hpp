// Conversions shared by the CAN bindings: the dicts of scape.can.motor_config into the library's
// configuration structs. Each raises ValueError naming a missing or bad key.
#pragma once

#include <pybind11/pybind11.h>

#include "scape/can/can_backend.hpp"

namespace scape::bindings {

scape::can::MotorRanges to_ranges(const pybind11::dict& d);
scape::can::CanBackendConfig to_backend_config(const pybind11::dict& d);

}  // namespace scape::bindings
