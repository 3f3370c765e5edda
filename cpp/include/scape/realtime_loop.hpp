// The real-time thread of the hardware loop: runs a CycleTask at a fixed rate with absolute-time
// sleeps (clock_nanosleep, CLOCK_MONOTONIC), SCHED_FIFO and mlockall when the process may use them
// (a one-time warning otherwise), and period statistics that Python reads while it runs.
// Nothing in the cycle path allocates or locks; data crosses threads through Seqlock.
#pragma once

#include <atomic>
#include <cstdint>
#include <cstring>
#include <string>
#include <thread>
#include <type_traits>

namespace scape {

// Single-writer seqlock for a trivially copyable value. store() never blocks; try_load() never
// blocks either: it returns false when a store was in progress (the reader keeps its old copy).
template <class T>
class Seqlock {
  static_assert(std::is_trivially_copyable_v<T>, "Seqlock needs a trivially copyable type");
  static constexpr size_t kWords = (sizeof(T) + 7) / 8;

 public:
  Seqlock() noexcept {
    for (auto& w : words_) w.store(0, std::memory_order_relaxed);
  }
  explicit Seqlock(const T& initial) noexcept : Seqlock() { store(initial); }

  void store(const T& value) noexcept {
    uint64_t buf[kWords] = {};
    std::memcpy(buf, &value, sizeof(T));
    const uint64_t s = seq_.load(std::memory_order_relaxed);
    seq_.store(s + 1, std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_release);
    for (size_t i = 0; i < kWords; ++i) words_[i].store(buf[i], std::memory_order_relaxed);
    seq_.store(s + 2, std::memory_order_release);
  }

  bool try_load(T& out) const noexcept {
    const uint64_t s1 = seq_.load(std::memory_order_acquire);
    if (s1 & 1u) return false;
    uint64_t buf[kWords];
    for (size_t i = 0; i < kWords; ++i) buf[i] = words_[i].load(std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_acquire);
    if (seq_.load(std::memory_order_relaxed) != s1) return false;
    std::memcpy(&out, buf, sizeof(T));
    return true;
  }

  // Spins until a consistent copy is read (for non-real-time readers).
  T load() const noexcept {
    T out;
    while (!try_load(out)) std::this_thread::yield();
    return out;
  }

  // Number of completed stores.
  uint64_t version() const noexcept { return seq_.load(std::memory_order_acquire) / 2; }

 private:
  std::atomic<uint64_t> seq_{0};
  std::atomic<uint64_t> words_[kWords];
};

// One control cycle of whatever the loop drives. Both calls run on the real-time thread.
class CycleTask {
 public:
  virtual ~CycleTask() = default;
  // Called once per period; now_ns is CLOCK_MONOTONIC at wake-up, cycle counts from 0.
  // Return false to end the loop (e.g. after a fault has been handled).
  virtual bool cycle(int64_t now_ns, uint64_t cycle) noexcept = 0;
  // Called once on the real-time thread after the last cycle (stop requested or cycle() false).
  virtual void finish(int64_t now_ns) noexcept = 0;
};

struct RealtimeOptions {
  double rate_hz = 500.0;
  bool realtime = true;   // try SCHED_FIFO + mlockall
  int priority = 80;      // SCHED_FIFO priority
  int cpu = -1;           // pin to this CPU when >= 0
};

// Period histogram and counters. Written by the loop thread only (relaxed atomics), read anywhere.
struct LoopStats {
  static constexpr int kBins = 1000;            // bins of kBinNs
  static constexpr int64_t kBinNs = 10'000;     // 10 us; the last bin collects everything above
  std::atomic<uint64_t> period_histogram[kBins];
  std::atomic<uint64_t> cycles{0};
  std::atomic<uint64_t> deadline_misses{0};     // cycles that finished after release + period
  std::atomic<uint64_t> skipped_periods{0};     // releases skipped after an overrun
  std::atomic<int64_t> period_min_ns{0};
  std::atomic<int64_t> period_max_ns{0};
  std::atomic<int64_t> wake_latency_max_ns{0};  // wake-up time minus release time, maximum
  std::atomic<int64_t> compute_max_ns{0};       // cycle() duration, maximum
  std::atomic<int64_t> compute_last_ns{0};
  std::atomic<double> period_sum_ns{0.0};
  std::atomic<double> period_sq_sum_ns{0.0};
  LoopStats() noexcept { reset(); }
  void reset() noexcept;
};

class RealtimeLoop {
 public:
  explicit RealtimeLoop(CycleTask& task, RealtimeOptions options = {});
  ~RealtimeLoop();  // stops and joins
  RealtimeLoop(const RealtimeLoop&) = delete;
  RealtimeLoop& operator=(const RealtimeLoop&) = delete;

  void start();             // throws std::logic_error when already started
  void request_stop() noexcept;
  void join();              // waits for the thread (after request_stop or a task that ended)
  bool running() const noexcept { return running_.load(std::memory_order_acquire); }
  bool finished() const noexcept { return finished_.load(std::memory_order_acquire); }

  const LoopStats& stats() const noexcept { return stats_; }
  const RealtimeOptions& options() const noexcept { return options_; }
  int64_t period_ns() const noexcept { return period_ns_; }
  // What the thread got: SCHED_FIFO / mlockall, or why not (empty when everything worked).
  bool realtime_scheduling() const noexcept { return fifo_.load(); }
  bool memory_locked() const noexcept { return locked_.load(); }
  std::string realtime_warning() const;

 private:
  void run() noexcept;

  CycleTask& task_;
  RealtimeOptions options_;
  int64_t period_ns_;
  LoopStats stats_;
  std::thread thread_;
  std::atomic<bool> stop_{false}, running_{false}, finished_{false};
  std::atomic<bool> fifo_{false}, locked_{false};
  std::atomic<int> fifo_errno_{0}, lock_errno_{0};
};

}  // namespace scape
