#include "app/provenance.hpp"

#include <omp.h>
#include <unistd.h>

#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <thread>
#include <vector>

namespace taut {
namespace {

std::vector<std::string>& arguments() {
  static std::vector<std::string> args;
  return args;
}

// Quoted only where a shell would split or expand it.
std::string shell_quoted(const std::string& a) {
  if (!a.empty() && a.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_./=:,+@%") ==
                        std::string::npos)
    return a;
  std::string q = "'";
  for (char c : a) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0 && line.find(':') != std::string::npos) return line.substr(line.find(':') + 2);
  return "unknown";
}

}  // namespace

void set_command_line(int argc, char** argv) {
  arguments().assign(argv, argv + argc);
  if (!arguments().empty()) arguments()[0] = "taut";  // not the build's path
}

std::string command_line() {
  std::string s;
  for (const std::string& a : arguments()) {
    if (!s.empty()) s += ' ';
    s += shell_quoted(a);
  }
  return s;
}

void ensure_wait_policy(char** argv) {
  // `bench strain` compares ipm with SDPA, which is slower under the passive policy (SDPA 9.1 to
  // 9.4 s against 6.8 to 8.7 s active on three_solvers, ipm the same): a benchmark, meant for a
  // quiet machine, gives both solvers the policy SDPA does best with.
  const bool bench_strain =
      argv[0] && argv[1] && argv[2] && std::strcmp(argv[1], "bench") == 0 && std::strcmp(argv[2], "strain") == 0;
  const char* want = bench_strain ? "ACTIVE" : "PASSIVE";
  const char* policy = std::getenv("OMP_WAIT_POLICY");
  // what a taut process chose (this one before its exec, or a parent such as `bench all`)
  const char* ours = std::getenv("TAUT_OMP_WAIT_POLICY");
  if (policy && !(ours && std::strcmp(ours, policy) == 0)) return;  // the user's choice
  if (policy && std::strcmp(policy, want) == 0) return;             // ours, after the exec
  const std::string had = policy ? policy : "";
  if (setenv("OMP_WAIT_POLICY", want, 1) == 0 && setenv("TAUT_OMP_WAIT_POLICY", want, 1) == 0)
    execv("/proc/self/exe", argv);
  // No /proc (or no exec): run as loaded, with the policy libgomp was loaded with (the one this
  // process was started with, or libgomp's own); the report says which.
  if (had.empty()) {
    unsetenv("OMP_WAIT_POLICY");
    unsetenv("TAUT_OMP_WAIT_POLICY");
  } else {
    setenv("OMP_WAIT_POLICY", had.c_str(), 1);
    setenv("TAUT_OMP_WAIT_POLICY", had.c_str(), 1);
  }
}

std::string omp_wait_policy() {
  const char* p = std::getenv("OMP_WAIT_POLICY");
  std::string s = p ? p : "unset (libgomp's default: spin, then sleep)";
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

nlohmann::json provenance(const std::string& renderer) {
  char date[32];
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  std::strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", &utc);
  char host[256] = "unknown";
  if (gethostname(host, sizeof host) != 0) std::snprintf(host, sizeof host, "unknown");
  host[sizeof host - 1] = '\0';
  return {
      {"tool", "taut"},
      {"version", tool_version()},
      {"command", command_line()},
      {"threads", omp_get_max_threads()},
      {"omp_wait_policy", omp_wait_policy()},
      {"date", date},
      {"machine", {{"host", host}, {"cpu", cpu_model()}, {"hardware_threads", std::thread::hardware_concurrency()}}},
      {"renderer", renderer.empty() ? nlohmann::json(nullptr) : nlohmann::json(renderer)}};
}

double report_time(double t) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.12g", t);
  return std::strtod(buf, nullptr);
}

}  // namespace taut
