#include "app/cli.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace taut::cli {

namespace {

// Our validators' name: their description becomes the option's type in --help (name_types).
const std::string kTyped = "taut-typed";

std::string in_quotes(const std::string& s) { return "'" + s + "'"; }

std::string number_text(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

// "taut", "taut run", "taut bench strain": the deepest (sub)command that was parsed.
const CLI::App* deepest(const CLI::App& app, std::string& path) {
  const CLI::App* cur = &app;
  path = "taut";
  for (;;) {
    const auto subs = cur->get_subcommands();
    if (subs.empty()) return cur;
    cur = subs.front();
    path += " " + cur->get_name();
  }
}

std::string what_command(const CLI::App& cmd, const CLI::App& top) { return &cmd == &top ? "command" : "benchmark"; }

std::vector<std::string> flag_names(const CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::Option* o : app.get_options()) {
    for (const std::string& l : o->get_lnames()) names.push_back("--" + l);
    for (const std::string& s : o->get_snames()) names.push_back("-" + s);
  }
  return names;
}

std::vector<std::string> command_names(const CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::App* s : app.get_subcommands([](const CLI::App*) { return true; })) names.push_back(s->get_name());
  return names;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

std::string suggestion(const std::string& word, const std::vector<std::string>& candidates) {
  if (word.size() <= 2) return "";  // -z: any one-letter flag is as close as another
  const std::string c = closest(word, candidates);
  return c.empty() ? "" : "; did you mean " + c + "?";
}

}  // namespace

CLI::Validator integer_in(long lo, long hi) {
  const std::string range = hi == std::numeric_limits<long>::max()
                                ? ">= " + std::to_string(lo)
                                : "in " + std::to_string(lo) + ".." + std::to_string(hi);
  return CLI::Validator(
      [lo, hi, range](std::string& s) -> std::string {
        long v = 0;
        const char* end = s.data() + s.size();
        const auto [p, ec] = std::from_chars(s.data() + (s.size() > 1 && s[0] == '+'), end, v);
        if (s.empty() || ec != std::errc() || p != end) return "must be an integer " + range + ", got " + in_quotes(s);
        if (v < lo || v > hi) return "must be an integer " + range + ", got " + s;
        return "";
      },
      "INT " + range, kTyped);
}

CLI::Validator number_in(double lo, double hi, bool open_below) {
  std::string range = (open_below ? "> " : ">= ") + number_text(lo);
  if (std::isfinite(hi)) range += " and <= " + number_text(hi);
  return CLI::Validator(
      [lo, hi, open_below, range](std::string& s) -> std::string {
        char* end = nullptr;
        const double v = s.empty() ? NAN : std::strtod(s.c_str(), &end);
        if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(v))
          return "must be a number " + range + ", got " + in_quotes(s);
        if ((open_below ? v <= lo : v < lo) || v > hi) return "must be a number " + range + ", got " + s;
        return "";
      },
      "NUMBER " + range, kTyped);
}

CLI::Validator one_of(std::vector<std::string> choices) {
  const std::string list = join(choices);
  return CLI::Validator(
      [choices, list](std::string& s) -> std::string {
        if (std::find(choices.begin(), choices.end(), s) != choices.end()) return "";
        return "must be one of " + list + ", got " + in_quotes(s) + suggestion(s, choices);
      },
      "{" + list + "}", kTyped);
}

void name_types(CLI::App& app) {
  for (CLI::Option* o : app.get_options())
    for (int i = 0;; ++i) {
      CLI::Validator* v = nullptr;
      try {
        v = o->get_validator(i);
      } catch (const CLI::OptionNotFound&) {
        break;
      }
      if (v->get_name() != kTyped) continue;
      o->type_name(v->get_description());
      v->description("");
    }
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) name_types(*sub);
}

std::string closest(const std::string& word, const std::vector<std::string>& candidates) {
  std::string best;
  size_t best_d = std::string::npos;
  for (const std::string& c : candidates) {
    const size_t d = edit_distance(word, c);
    if (d < best_d) best_d = d, best = c;
  }
  // a typo: a couple of letters wrong, or a third of a long name
  const size_t allowed = std::max<size_t>(2, word.size() / 3);
  return best_d <= allowed && best_d < word.size() ? best : "";
}

std::string parse_error_line(const CLI::App& app, const CLI::ParseError& e) {
  std::string path;
  const CLI::App* cmd = deepest(app, path);
  const std::string help = " (" + path + " --help lists them)";
  const std::vector<std::string> rest = cmd->remaining();
  const std::vector<std::string> commands = command_names(*cmd);
  const bool wants_command = !commands.empty() && cmd->get_subcommands().empty();
  // a wrong command name, then an unknown flag, are the likeliest causes of every other complaint
  for (const std::string& a : rest)
    if (wants_command && !a.empty() && a[0] != '-')
      return path + ": unknown " + what_command(*cmd, app) + " " + in_quotes(a) + suggestion(a, commands) + " (" +
             what_command(*cmd, app) + "s: " + join(commands) + ")";
  for (const std::string& a : rest)
    if (a.size() > 1 && a[0] == '-') {
      const std::string name = a.substr(0, a.find('='));
      return path + ": unknown option " + name + suggestion(name, flag_names(*cmd)) + help;
    }
  if (wants_command) return path + ": a " + what_command(*cmd, app) + " is required: " + join(commands);
  if (!rest.empty())
    return path + ": unexpected argument " + in_quotes(rest.front()) + " (" + path + " --help lists what it takes)";
  std::string what = e.what();
  if (e.get_name() == "ArgumentMismatch") {  // --steps with nothing after it
    const std::string name = what.substr(0, what.find(':'));
    for (const CLI::Option* o : cmd->get_options())
      if (o->check_name(name)) return path + ": " + name + " needs a value: " + o->get_type_name();
  }
  // CLI11's "NAME: message" of a validator reads as "NAME message" ("--steps must be ...")
  if (const size_t colon = what.find(": must be "); colon != std::string::npos) what.erase(colon, 1);
  return path + ": " + what;
}

}  // namespace taut::cli
