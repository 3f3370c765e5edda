// The protocols the motor map can name. A new protocol adds one line here (docs/hardware.md).
#include <stdexcept>

#include "scape/can/mit_protocol.hpp"
#include "scape/can/motor_protocol.hpp"
#include "scape/can/odrive_protocol.hpp"

namespace scape::can {

std::vector<std::string> motor_protocol_names() { return {"mit", "odrive_cansimple"}; }

std::unique_ptr<MotorProtocol> make_motor_protocol(const std::string& name, const MotorRanges& ranges,
                                                   bool extended_reply) {
  if (name == "mit") return std::make_unique<MitProtocol>(ranges, extended_reply);
  if (name == "odrive_cansimple") return std::make_unique<OdriveProtocol>(ranges);
  std::string known;
  for (const std::string& n : motor_protocol_names()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("motor protocol '" + name + "' is not one of: " + known);
}

}  // namespace scape::can
