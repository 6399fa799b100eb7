#pragma once
// Where a result came from, in every report.json and bench output (issues 19 and 22): the tool's
// version, the command line, threads, date, machine and renderer, so that results from different
// builds or machines are never compared as if they were one.
#include <nlohmann/json.hpp>
#include <string>

namespace taut {

// `git describe` of the build (cmake/version.cmake), e.g. "0.1.0-gf0f52c7-dirty".
const char* tool_version();

// OpenMP threads that wait for work sleep instead of spinning (OMP_WAIT_POLICY=PASSIVE), unless
// the environment names a policy. libgomp reads the variable once, when it is loaded, so main()
// calls this first: it sets the variable and executes the program again (same process, same
// arguments), once. Measured on issue 20's first scene (a 16 x 16 sheet onto a sphere, 60 steps,
// this 2-core VM): with one competing process, two spinning threads took 7.91 s and one 4.36 s;
// two passive threads 4.55 s. On the quiet machine passive and active measured the same (3.6 to
// 3.9 s, against 4.4 s on one thread). `taut bench strain` gets ACTIVE instead (SDPA, its
// baseline, is slower passive). A policy a parent taut process chose (TAUT_OMP_WAIT_POLICY names
// it) is decided again, so `bench all`'s cells get their own. Returns only when no re-execution
// happened.
void ensure_wait_policy(char** argv);
// The policy in force: the environment's OMP_WAIT_POLICY, lower-cased ("passive" by the above).
std::string omp_wait_policy();

// main() records its arguments once, before anything runs.
void set_command_line(int argc, char** argv);
// The arguments as one shell-quoted line ("taut run 'my scene.lua' --out o").
std::string command_line();

// {"tool", "version", "command", "threads", "omp_wait_policy", "date" (UTC, ISO 8601), "machine": {"host", "cpu",
// "hardware_threads"}, "renderer"}; `renderer` is the GL renderer's description, or null where no
// GL context was made.
nlohmann::json provenance(const std::string& renderer = "");

// A simulated time (k steps of dt) rounded to 12 significant digits, so that 3 * 0.02 is written
// 0.06, not 0.060000000000000005: the step defines the time, not the float product.
double report_time(double t);

}  // namespace taut
