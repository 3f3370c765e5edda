#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <stdexcept>

#include "scape/realtime_loop.hpp"

namespace scape {

namespace {
int64_t monotonic_ns() noexcept {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return int64_t(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

timespec to_timespec(int64_t ns) noexcept {
  timespec ts;
  ts.tv_sec = static_cast<time_t>(ns / 1000000000LL);
  ts.tv_nsec = static_cast<long>(ns % 1000000000LL);
  return ts;
}

void atomic_max(std::atomic<int64_t>& a, int64_t v) noexcept {
  if (v > a.load(std::memory_order_relaxed)) a.store(v, std::memory_order_relaxed);
}

std::atomic<bool> g_warned{false};
}  // namespace

void LoopStats::reset() noexcept {
  for (auto& b : period_histogram) b.store(0, std::memory_order_relaxed);
  cycles = 0;
  deadline_misses = 0;
  skipped_periods = 0;
  period_min_ns = 0;
  period_max_ns = 0;
  wake_latency_max_ns = 0;
  compute_max_ns = 0;
  compute_last_ns = 0;
  period_sum_ns = 0.0;
  period_sq_sum_ns = 0.0;
}

RealtimeLoop::RealtimeLoop(CycleTask& task, RealtimeOptions options)
    : task_(task), options_(options) {
  if (!(options.rate_hz > 0.0) || options.rate_hz > 20000.0)
    throw std::invalid_argument("RealtimeLoop: rate_hz must be in (0, 20000], got " +
                                std::to_string(options.rate_hz));
  period_ns_ = static_cast<int64_t>(std::llround(1e9 / options.rate_hz));
}

RealtimeLoop::~RealtimeLoop() {
  request_stop();
  if (thread_.joinable()) thread_.join();
}

void RealtimeLoop::start() {
  if (thread_.joinable() || finished_) throw std::logic_error("RealtimeLoop already started");
  stop_ = false;
  running_ = true;
  thread_ = std::thread([this] { run(); });
}

void RealtimeLoop::request_stop() noexcept { stop_.store(true, std::memory_order_release); }

void RealtimeLoop::join() {
  if (thread_.joinable()) thread_.join();
}

std::string RealtimeLoop::realtime_warning() const {
  std::string w;
  if (!options_.realtime) return "real-time scheduling not requested";
  if (!fifo_) w += std::string("SCHED_FIFO refused (") + std::strerror(fifo_errno_) + ")";
  if (!locked_) w += std::string(w.empty() ? "" : "; ") + "mlockall refused (" + std::strerror(lock_errno_) + ")";
  return w;
}

void RealtimeLoop::run() noexcept {
  if (options_.realtime) {
    sched_param sp{};
    sp.sched_priority = options_.priority;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    fifo_ = rc == 0;
    fifo_errno_ = rc;
    if (::mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      locked_ = true;
    } else {
      lock_errno_ = errno;
    }
    if ((!fifo_ || !locked_) && !g_warned.exchange(true)) {
      std::fprintf(stderr,
                   "scape: warning: real-time loop runs without %s%s%s (grant CAP_SYS_NICE / "
                   "CAP_IPC_LOCK or rtprio/memlock limits); timing may suffer\n",
                   fifo_ ? "" : "SCHED_FIFO", (!fifo_ && !locked_) ? " and " : "", locked_ ? "" : "mlockall");
    }
  }
  if (options_.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(options_.cpu, &set);
    pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
  }

  const int64_t period = period_ns_;
  int64_t release = monotonic_ns() + period;
  int64_t previous_wake = 0;
  uint64_t cycle = 0;
  int64_t now = 0;
  while (!stop_.load(std::memory_order_acquire)) {
    const timespec ts = to_timespec(release);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    const int64_t wake = monotonic_ns();
    atomic_max(stats_.wake_latency_max_ns, wake - release);
    if (previous_wake != 0) {
      const int64_t p = wake - previous_wake;
      int bin = static_cast<int>(p / LoopStats::kBinNs);
      if (bin >= LoopStats::kBins) bin = LoopStats::kBins - 1;
      if (bin < 0) bin = 0;
      stats_.period_histogram[bin].fetch_add(1, std::memory_order_relaxed);
      if (stats_.period_min_ns.load(std::memory_order_relaxed) == 0 || p < stats_.period_min_ns.load(std::memory_order_relaxed))
        stats_.period_min_ns.store(p, std::memory_order_relaxed);
      atomic_max(stats_.period_max_ns, p);
      const double pd = static_cast<double>(p);
      stats_.period_sum_ns.store(stats_.period_sum_ns.load(std::memory_order_relaxed) + pd, std::memory_order_relaxed);
      stats_.period_sq_sum_ns.store(stats_.period_sq_sum_ns.load(std::memory_order_relaxed) + pd * pd,
                                    std::memory_order_relaxed);
    }
    previous_wake = wake;

    const bool go_on = task_.cycle(wake, cycle++);
    now = monotonic_ns();
    const int64_t compute = now - wake;
    stats_.compute_last_ns.store(compute, std::memory_order_relaxed);
    atomic_max(stats_.compute_max_ns, compute);
    stats_.cycles.fetch_add(1, std::memory_order_relaxed);
    if (now > release + period) {
      stats_.deadline_misses.fetch_add(1, std::memory_order_relaxed);
      // Skip the releases already passed rather than running a burst of late cycles.
      const int64_t behind = (now - release) / period;
      stats_.skipped_periods.fetch_add(static_cast<uint64_t>(behind - 1 > 0 ? behind - 1 : 0),
                                       std::memory_order_relaxed);
      release += behind * period;
    }
    release += period;
    if (!go_on) break;
  }
  task_.finish(monotonic_ns());
  running_.store(false, std::memory_order_release);
  finished_.store(true, std::memory_order_release);
}

}  // namespace scape
