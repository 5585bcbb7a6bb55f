#pragma once
// Command-line conventions shared by stylecast, stylecast-node and stylecast-sim: number checks
// whose messages state the allowed values in words, and one way to report a usage error (one
// line naming the option, exit code 2). Header-only: CLI11 is header-only too, and only the
// programs' option parsing includes this.

#include <CLI/CLI.hpp>

#include <iostream>
#include <sstream>
#include <string>

namespace stylecast::cli {

/// Exit code of every usage error (bad option, bad value, missing argument).
inline constexpr int kUsageExitCode = 2;

namespace detail {
/// A number as a user would write it: 0.25, 1e+06, 64 (not 0.250000 or 1797...).
template <typename T>
std::string words(T v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

template <typename T>
bool parse(const std::string& text, T& v) {
  return CLI::detail::lexical_cast(text, v);
}
}  // namespace detail

namespace detail {
/// A number passing `test`, else "must be WHAT, got TEXT".
template <typename Test>
CLI::Validator bound(Test test, const std::string& what, const std::string& name) {
  return CLI::Validator(
      [test, what](std::string& text) -> std::string {
        double v = 0;
        if (!parse(text, v)) return "'" + text + "' is not a number";
        return test(v) ? std::string() : "must be " + what + ", got " + text;
      },
      what, name);
}
}  // namespace detail

/// Any number: "'many' is not a number". For options whose range a program checks itself,
/// in one place for its flags and its config file (stylecast-node's validate()).
inline CLI::Validator number() {
  return detail::bound([](double) { return true; }, "a number", "NUMBER");
}
/// Accepts numbers > 0: "must be > 0, got 0".
inline CLI::Validator positive() {
  return detail::bound([](double v) { return v > 0; }, "> 0", "POSITIVE");
}
/// Accepts numbers >= 0: "must be >= 0, got -3".
inline CLI::Validator non_negative() {
  return detail::bound([](double v) { return v >= 0; }, ">= 0", "NONNEGATIVE");
}

/// Accepts lo <= v <= hi: "must be in [1, 64], got 0".
template <typename T>
CLI::Validator in_range(T lo, T hi) {
  const std::string range = "[" + detail::words(lo) + ", " + detail::words(hi) + "]";
  return CLI::Validator(
      [lo, hi, range](std::string& text) -> std::string {
        T v{};
        if (!detail::parse(text, v)) return "'" + text + "' is not a number in " + range;
        return (v >= lo && v <= hi) ? std::string() : "must be in " + range + ", got " + text;
      },
      "in " + range, "");
}

/// Handles what CLI::App::parse threw: help is printed (exit 0); anything else is one line,
/// "PROGRAM: error: --option: what is wrong (--help lists the options)", exit 2.
inline int report(const CLI::App& app, const CLI::ParseError& e, const std::string& program) {
  if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return app.exit(e);
  std::string what = e.what();
  while (!what.empty() && (what.back() == '\n' || what.back() == ' ')) what.pop_back();
  std::cerr << program << ": error: " << what << " (--help lists the options)\n";
  return kUsageExitCode;
}

}  // namespace stylecast::cli
