#include "app/util.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <sstream>

namespace fs = std::filesystem;

namespace taut {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string bench_number(double v) {
  std::ostringstream s;
  s.precision(12);
  s << v;
  return s.str();
}

double mean(const std::vector<double>& v) {
  return v.empty() ? 0.0 : std::accumulate(v.begin(), v.end(), 0.0) / double(v.size());
}

namespace {
constexpr double kTerminalInterval = 0.2;  // s between rewrites on a terminal
constexpr double kLogInterval = 5.0;       // s between lines in a log: short logs, still a sign of life
}  // namespace

Progress::Progress(std::string label, int total, bool enabled, bool lines, int start)
    : label_(std::move(label)),
      total_(total),
      start_(start),
      enabled_(enabled),
      tty_(isatty(STDERR_FILENO)),
      lines_(lines) {}

void Progress::update(int done, double elapsed, double simulated) {
  if (!enabled_ || (!tty_ && !lines_)) return;
  const auto now = Clock::now();
  const double since = std::chrono::duration<double>(now - last_).count();
  if (done > start_ + 1 && done < total_ && since < (tty_ ? kTerminalInterval : kLogInterval)) return;
  last_ = now;
  const double per_step = done > start_ ? elapsed / (done - start_) : 0.0;
  char sim[48] = "";
  if (simulated >= 0) std::snprintf(sim, sizeof sim, ", t = %.4g s", simulated);
  std::fprintf(stderr, "%s%s: step %d/%d%s, %.1f s, %.1f ms/step, %.0f s left%s", tty_ ? "\r" : "", label_.c_str(),
               done, total_, sim, elapsed, 1e3 * per_step, per_step * (total_ - done), tty_ ? "   " : "\n");
  if (tty_ && done == total_) std::fprintf(stderr, "\n");
}

void Progress::finish(int done, double elapsed, const std::string& status) {
  if (!enabled_) return;
  std::fprintf(stderr, "%s%s: step %d/%d, %.1f s, %s%s\n", tty_ ? "\r" : "", label_.c_str(), done, total_, elapsed,
               status.c_str(), tty_ ? "   " : "");
}

void write_file_atomically(const std::string& path, const std::string& bytes, bool sync) {
  const std::string part = path + ".part";
  auto fail = [&](int err) {
    ::unlink(part.c_str());
    throw std::runtime_error(path + ": cannot write: " + std::strerror(err));
  };
  const int fd = ::open(part.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) fail(errno);
  for (size_t at = 0; at < bytes.size();) {
    const ssize_t n = ::write(fd, bytes.data() + at, bytes.size() - at);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : EIO;
      ::close(fd);
      fail(err);
    }
    at += size_t(n);
  }
  if (sync && ::fsync(fd) != 0) {
    const int err = errno;
    ::close(fd);
    fail(err);
  }
  if (::close(fd) != 0) fail(errno);
  if (::rename(part.c_str(), path.c_str()) != 0) fail(errno);
}

std::string shell_quote(const std::string& a) {
  std::string q = "'";
  for (char ch : a) q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return q + "'";
}

int run_plot_script(const std::string& who, const std::string& dir, const std::string& name, const char* script) {
  const fs::path path = fs::path(dir) / name;
  try {
    write_file_atomically(path.string(), script);
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "%s: %s\n", who.c_str(), e.what());
    return 1;
  }
  // Debian's interpreter, which sees python3-matplotlib, before whatever python3 the PATH finds
  // first (a pyenv shim, say)
  const std::string python = fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
  const std::string cmd = python + " " + shell_quote(path.string()) + " " + shell_quote(dir);
  const int rc = std::system(cmd.c_str());
  if (rc == 0) return 0;
  std::fprintf(stderr, "%s: plotting failed (%s exited %d); bench.json and the traces are written\n", who.c_str(),
               cmd.c_str(), rc);
  return 1;
}

}  // namespace taut
