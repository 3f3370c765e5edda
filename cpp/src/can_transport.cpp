#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <stdexcept>

#include "scape/can/can_transport.hpp"

#ifndef SO_RXQ_OVFL
#define SO_RXQ_OVFL 40
#endif

namespace scape::can {


bool socketcan_available() noexcept {
  const int fd = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd < 0) return false;
  ::close(fd);
  return true;
}

SocketCanTransport::SocketCanTransport(const std::string& interface,
                                       const std::vector<uint32_t>& receive_ids)
    : interface_(interface) {
  fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd_ < 0) {
    const int err = errno;
    throw std::runtime_error("SocketCAN is not available: socket(AF_CAN, SOCK_RAW, CAN_RAW) failed (" +
                             std::string(std::strerror(err)) +
                             "). This kernel has no CAN support; use a machine with SocketCAN or the "
                             "HIL VM (docs/hil.md).");
  }
  if (interface.size() >= IFNAMSIZ) {
    ::close(fd_);
    throw std::runtime_error("CAN interface name too long: " + interface);
  }
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, interface.c_str(), IFNAMSIZ - 1);
  if (::ioctl(fd_, SIOCGIFINDEX, &ifr) < 0) {
    const int err = errno;
    ::close(fd_);
    throw std::runtime_error("CAN interface " + interface + " not found (" + std::strerror(err) +
                             "); bring it up first, e.g. `ip link set up " + interface + "`");
  }
  std::vector<can_filter> filters;
  for (uint32_t id : receive_ids) filters.push_back({id & CAN_SFF_MASK, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG});
  if (!filters.empty() &&
      ::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(), socklen_t(filters.size() * sizeof(can_filter))) < 0) {
    const int err = errno;
    ::close(fd_);
    throw std::runtime_error("CAN_RAW_FILTER failed on " + interface + ": " + std::strerror(err));
  }
  can_err_mask_t err_mask = CAN_ERR_MASK;
  ::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof(err_mask));
  int on = 1;
  ::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMP, &on, sizeof(on));
  ::setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof(on));
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) < 0) {
    const int err = errno;
    ::close(fd_);
    throw std::runtime_error("bind to CAN interface " + interface + " failed: " + std::strerror(err));
  }
}

SocketCanTransport::~SocketCanTransport() {
  if (fd_ >= 0) ::close(fd_);
}

bool SocketCanTransport::send(const CanFrame& frame) noexcept {
  can_frame f{};
  f.can_id = frame.id & CAN_SFF_MASK;
  f.can_dlc = std::min<uint8_t>(frame.len, 8);
  std::memcpy(f.data, frame.data, 8);
  const ssize_t n = ::write(fd_, &f, sizeof(f));
  if (n != static_cast<ssize_t>(sizeof(f))) {
    ++stats_.tx_failed;
    return false;
  }
  ++stats_.tx_frames;
  return true;
}

int SocketCanTransport::receive(CanFrame* out, int max) noexcept {
  int count = 0;
  while (count < max) {
    can_frame f;
    iovec iov{&f, sizeof(f)};
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timeval)) + CMSG_SPACE(sizeof(uint32_t)) + 64];
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof(control);
    const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n < 0) break;  // EAGAIN: nothing more; other errors: try again next cycle
    if (n < static_cast<ssize_t>(sizeof(can_frame))) continue;
    CanFrame& o = out[count];
    o.timestamp_ns = 0;
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_TIMESTAMP) {
        timeval tv;
        std::memcpy(&tv, CMSG_DATA(c), sizeof(tv));
        o.timestamp_ns = int64_t(tv.tv_sec) * 1000000000LL + int64_t(tv.tv_usec) * 1000;
      } else if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
        uint32_t drops;
        std::memcpy(&drops, CMSG_DATA(c), sizeof(drops));
        if (drops > last_drop_count_) stats_.rx_dropped += drops - last_drop_count_;
        last_drop_count_ = drops;
      }
    }
    if (o.timestamp_ns == 0) o.timestamp_ns = frame_clock_ns();
    o.error = (f.can_id & CAN_ERR_FLAG) != 0;
    o.id = o.error ? (f.can_id & CAN_ERR_MASK) : (f.can_id & CAN_SFF_MASK);
    o.len = std::min<uint8_t>(f.can_dlc, 8);
    std::memcpy(o.data, f.data, 8);
    if (o.error)
      ++stats_.rx_error_frames;
    else
      ++stats_.rx_frames;
    ++count;
  }
  return count;
}

// ---- in-process loopback bus ----

LoopbackBus::Endpoint::Endpoint(std::shared_ptr<LoopbackBus> bus, std::vector<uint32_t> receive_ids,
                                size_t capacity)
    : bus_(std::move(bus)), ids_(std::move(receive_ids)), ring_(capacity) {}

LoopbackBus::Endpoint::~Endpoint() {
  std::lock_guard<std::mutex> lock(bus_->mutex_);
  auto& e = bus_->endpoints_;
  e.erase(std::remove(e.begin(), e.end(), this), e.end());
}

void LoopbackBus::Endpoint::deliver(const CanFrame& frame) noexcept {
  if (!ids_.empty() && std::find(ids_.begin(), ids_.end(), frame.id) == ids_.end()) return;
  if (count_ == ring_.size()) {
    ++stats_.rx_dropped;
    return;
  }
  ring_[(head_ + count_) % ring_.size()] = frame;
  ++count_;
}

bool LoopbackBus::Endpoint::send(const CanFrame& frame) noexcept {
  CanFrame f = frame;
  f.timestamp_ns = frame_clock_ns();
  std::lock_guard<std::mutex> lock(bus_->mutex_);
  for (Endpoint* e : bus_->endpoints_)
    if (e != this) e->deliver(f);
  ++stats_.tx_frames;
  return true;
}

int LoopbackBus::Endpoint::receive(CanFrame* out, int max) noexcept {
  std::lock_guard<std::mutex> lock(bus_->mutex_);
  int n = 0;
  while (n < max && count_ > 0) {
    out[n++] = ring_[head_];
    head_ = (head_ + 1) % ring_.size();
    --count_;
  }
  stats_.rx_frames += n;
  return n;
}

std::unique_ptr<LoopbackBus::Endpoint> LoopbackBus::endpoint(std::vector<uint32_t> receive_ids, size_t capacity) {
  auto e = std::make_unique<Endpoint>(shared_from_this(), std::move(receive_ids), capacity);
  std::lock_guard<std::mutex> lock(mutex_);
  endpoints_.push_back(e.get());
  return e;
}

}  // namespace scape::can
