// The transport the CAN backend talks through: send one frame, drain received frames. The loop
// does not know which transport it has: SocketCAN on a real or virtual bus, or the in-process
// loopback bus of the unit tests.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "scape/can/can_frame.hpp"

namespace scape::can {

struct TransportStats {
  uint64_t tx_frames = 0;     // frames handed to the bus
  uint64_t tx_failed = 0;     // send() that failed (queue full, bus down)
  uint64_t rx_frames = 0;     // data frames received (after filtering)
  uint64_t rx_error_frames = 0;  // error frames reported by the driver
  uint64_t rx_dropped = 0;    // frames the kernel dropped because the socket queue was full
};

class CanTransport {
 public:
  virtual ~CanTransport() = default;
  // Queues one frame; false when it could not be queued. Never blocks.
  virtual bool send(const CanFrame& frame) noexcept = 0;
  // Moves up to max received frames into out and returns how many; never blocks. Error frames
  // come back with frame.error = true.
  virtual int receive(CanFrame* out, int max) noexcept = 0;
  virtual const TransportStats& stats() const noexcept = 0;
  virtual const char* kind() const noexcept = 0;
};

// SocketCAN raw socket on an interface (can0, vcan0): non-blocking, receive filter for the given
// ids (exact match, standard frames), error frames enabled, kernel receive timestamps
// (SO_TIMESTAMP), drop counter (SO_RXQ_OVFL). The socket does not see its own frames.
class SocketCanTransport : public CanTransport {
 public:
  // Throws std::runtime_error with a clear message when the kernel has no SocketCAN or the
  // interface does not exist.
  SocketCanTransport(const std::string& interface, const std::vector<uint32_t>& receive_ids);
  ~SocketCanTransport() override;
  SocketCanTransport(const SocketCanTransport&) = delete;
  SocketCanTransport& operator=(const SocketCanTransport&) = delete;

  bool send(const CanFrame& frame) noexcept override;
  int receive(CanFrame* out, int max) noexcept override;
  const TransportStats& stats() const noexcept override { return stats_; }
  const char* kind() const noexcept override { return "socketcan"; }
  const std::string& interface() const noexcept { return interface_; }

 private:
  int fd_ = -1;
  std::string interface_;
  TransportStats stats_;
  uint32_t last_drop_count_ = 0;
};

// True when this kernel can open an AF_CAN raw socket.
bool socketcan_available() noexcept;

// An in-process bus for tests on machines without SocketCAN: every frame sent by one endpoint is
// delivered to every other endpoint whose filter accepts it. Endpoints use a mutex (tests only; the
// SocketCAN path has no lock).
class LoopbackBus : public std::enable_shared_from_this<LoopbackBus> {
 public:
  class Endpoint : public CanTransport {
   public:
    Endpoint(std::shared_ptr<LoopbackBus> bus, std::vector<uint32_t> receive_ids, size_t capacity);
    ~Endpoint() override;
    bool send(const CanFrame& frame) noexcept override;
    int receive(CanFrame* out, int max) noexcept override;
    const TransportStats& stats() const noexcept override { return stats_; }
    const char* kind() const noexcept override { return "loopback"; }

   private:
    friend class LoopbackBus;
    void deliver(const CanFrame& frame) noexcept;  // called with the bus lock held
    std::shared_ptr<LoopbackBus> bus_;
    std::vector<uint32_t> ids_;  // empty = accept all
    std::vector<CanFrame> ring_;
    size_t head_ = 0, count_ = 0;
    TransportStats stats_;
  };

  static std::shared_ptr<LoopbackBus> create() { return std::shared_ptr<LoopbackBus>(new LoopbackBus()); }
  // An endpoint receiving only the given ids (empty: all ids).
  std::unique_ptr<Endpoint> endpoint(std::vector<uint32_t> receive_ids = {}, size_t capacity = 4096);

 private:
  LoopbackBus() = default;
  std::mutex mutex_;
  std::vector<Endpoint*> endpoints_;
};

}  // namespace scape::can
