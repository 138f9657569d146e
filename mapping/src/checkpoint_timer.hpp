#pragma once
// When long work in progress is saved: every so many seconds, between chunks
// of items run in parallel. Callers run items whose results do not depend on
// how they are chunked, so the clock changes only what a kill loses.
#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cstddef>

namespace biscale::mapping::detail {

class CheckpointTimer {
 public:
  explicit CheckpointTimer(double seconds) : seconds_(seconds), saved_(Clock::now()) {}
  /// Whether the seconds have passed since the last save.
  bool due() const { return std::chrono::duration<double>(Clock::now() - saved_).count() >= seconds_; }
  void saved() { saved_ = Clock::now(); }
  /// Items run in parallel between two looks at the clock: 8 per thread
  /// allowed, enough to keep the threads busy.
  static std::size_t chunk() {
    const std::size_t threads =
        std::min(std::size_t(std::max(1, tbb::this_task_arena::max_concurrency())),
                 tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
    return 8 * std::max<std::size_t>(1, threads);
  }

 private:
  using Clock = std::chrono::steady_clock;
  double seconds_;
  Clock::time_point saved_;
};

}  // namespace biscale::mapping::detail
