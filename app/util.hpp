#pragma once
// Small pieces every command shares: statistics for reports, progress on stderr, and the plotting
// scripts a bench writes beside its results and runs. Timers are engine/timer.hpp.
#include <string>
#include <vector>

#include "engine/timer.hpp"

namespace taut {

// 0 for no values (callers that must tell "none" from 0 check for empty first).
double median(std::vector<double> v);
double mean(const std::vector<double>& v);
// A number as the benches write it into scene files and messages: 12 significant digits, so that
// 0.1 reads 0.1 (a bench's figures need no more).
std::string bench_number(double v);

// A progress line on stderr: rewritten in place on a terminal (at most five times a second);
// without one, a line every few seconds when `lines` is set, else nothing.
class Progress {
 public:
  Progress(std::string label, int total, bool enabled, bool lines = false);
  // `done` of `total` steps after `elapsed` seconds.
  void update(int done, double elapsed);
  // The last line, ended (a run's outcome after it).
  void finish(int done, double elapsed, const std::string& status);

 private:
  std::string label_;
  int total_;
  bool enabled_, tty_, lines_;
  Clock::time_point last_{};
};

// 'a' for the shell, whatever a holds.
std::string shell_quote(const std::string& a);

// Writes `script` to DIR/NAME and runs it with Debian's python3 (which sees python3-matplotlib)
// as `python3 DIR/NAME DIR`. Returns 0, or prints why it failed (prefixed by `who`) and returns 1.
int run_plot_script(const std::string& who, const std::string& dir, const std::string& name, const char* script);

}  // namespace taut
