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
  // `start`: the steps already done when it starts (a resumed run), left out of ms/step
  Progress(std::string label, int total, bool enabled, bool lines = false, int start = 0);
  // `done` of `total` steps after `elapsed` seconds; `simulated`: the simulated time reached, s
  // (left out when negative).
  void update(int done, double elapsed, double simulated = -1);
  // The last line, ended (a run's outcome after it).
  void finish(int done, double elapsed, const std::string& status);

 private:
  std::string label_;
  int total_, start_;
  bool enabled_, tty_, lines_;
  Clock::time_point last_{};
};

// Writes `bytes` to PATH.part, then renames it to PATH: the file is complete or absent, never
// partial. `sync`: also flushed to the disk before the rename (checkpoints). Throws
// std::runtime_error "PATH: cannot write: REASON" (a full disk, a vanished folder), leaving no .part.
void write_file_atomically(const std::string& path, const std::string& bytes, bool sync = false);

// 'a' for the shell, whatever a holds.
std::string shell_quote(const std::string& a);

// Writes `script` to DIR/NAME and runs it with Debian's python3 (which sees python3-matplotlib)
// as `python3 DIR/NAME DIR`. Returns 0, or prints why it failed (prefixed by `who`) and returns 1.
int run_plot_script(const std::string& who, const std::string& dir, const std::string& name, const char* script);

}  // namespace taut
