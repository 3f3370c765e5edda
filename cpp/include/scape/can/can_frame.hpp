// A classic CAN frame as the transports and protocols exchange it (11-bit ids, up to 8 data bytes).
#pragma once

#include <cstdint>
#include <ctime>

namespace scape::can {

struct CanFrame {
  uint32_t id = 0;          // 11-bit standard identifier
  uint8_t len = 0;          // data length code, 0..8
  uint8_t data[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  int64_t timestamp_ns = 0; // receive time (kernel timestamp where available), CLOCK_REALTIME ns
  bool error = false;       // an error frame reported by the controller/driver (id holds the class)
};

// The clock of CanFrame::timestamp_ns (the kernel stamps received frames with CLOCK_REALTIME).
inline int64_t frame_clock_ns() noexcept {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return int64_t(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

}  // namespace scape::can
