#pragma once
// The command line's checks and messages: typed validators whose errors read as people write
// ranges ("--steps must be an integer >= 0, got 'abc'"), and one line for every parse error, with
// the closest valid flag or command ("unknown option --stpes; did you mean --steps?").
#include <CLI/CLI.hpp>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace taut::cli {

// An integer (the whole text, no fraction, no exponent) within [lo, hi].
CLI::Validator integer_in(long lo, long hi);
inline CLI::Validator integer_at_least(long lo) { return integer_in(lo, std::numeric_limits<long>::max()); }
// A finite number above `lo` (strictly when `open`) and at most `hi`.
CLI::Validator number_in(double lo, double hi, bool open_below = false);
inline CLI::Validator number_above(double lo) { return number_in(lo, HUGE_VAL, true); }
inline CLI::Validator number_at_least(double lo) { return number_in(lo, HUGE_VAL, false); }
// One of `choices`.
CLI::Validator one_of(std::vector<std::string> choices);

// After every option is declared: our validators' descriptions become their options' types in
// --help ("--steps INT >= 0" rather than CLI11's "INT:...").
void name_types(CLI::App& app);

// The candidate closest to `word` by edit distance, when close enough to be a likely typo; else "".
std::string closest(const std::string& word, const std::vector<std::string>& candidates);

// One line for a parse error of `app` (the top-level command, after parse threw `e`): names the
// (sub)command, the flag, what it expects and the closest valid flag or command.
std::string parse_error_line(const CLI::App& app, const CLI::ParseError& e);

}  // namespace taut::cli
