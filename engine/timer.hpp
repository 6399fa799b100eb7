#pragma once
// Wall-clock time for reports and traces: one clock for the engine and the app.
#include <chrono>

namespace taut {

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Seconds since it was made (or restarted).
class Stopwatch {
 public:
  double seconds() const { return seconds_since(t0_); }
  void restart() { t0_ = Clock::now(); }

 private:
  Clock::time_point t0_ = Clock::now();
};

}  // namespace taut
