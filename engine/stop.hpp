#pragma once
// A request to abandon the step in progress (SIGINT or SIGTERM in the app; the engine knows no
// signals). The long loops (Newton's iterations, ipm's, the strain stage's rounds, the collision
// stage's detection passes, narain's batches, each stage of a step) check it and throw
// StopRequested, so that a step of minutes gives way within about one iteration. The thrown step
// leaves its State partly advanced: whoever stops keeps a copy of the last completed one.
#include <atomic>

namespace taut {

// Not a std::exception: no handler of solver failures takes it for one.
struct StopRequested {};

namespace detail {
inline std::atomic<bool> stop_flag{false};
static_assert(std::atomic<bool>::is_always_lock_free, "request_stop must be async-signal-safe");
}  // namespace detail

// Async-signal-safe.
inline void request_stop() noexcept { detail::stop_flag.store(true, std::memory_order_relaxed); }
inline void clear_stop() noexcept { detail::stop_flag.store(false, std::memory_order_relaxed); }
inline bool stop_requested() noexcept { return detail::stop_flag.load(std::memory_order_relaxed); }
// Call only outside parallel regions: an exception must not leave an OpenMP region.
inline void check_stop() {
  if (stop_requested()) throw StopRequested{};
}

}  // namespace taut
