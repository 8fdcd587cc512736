// sai::cli: the command-line conventions every sai binary follows, on CLI11 (libcli11-dev).
//
// Promises:
//  * parse() runs CLI11 on argv: unknown options ("NAME: unknown option '--x'") and stray
//    arguments are errors, `-h/--help`
//    prints the help generated from the same definition to stdout. It returns std::nullopt when
//    the program should go on, otherwise the exit code: 0 after --help, 2 after a bad command line
//    (the message goes to stderr as "NAME: <what was wrong> (see NAME --help)").
//  * The number validators (finite, positive, non_negative, in_range) reject text that is not a
//    whole number, NaN and +-Inf (CLI11's own Range/PositiveNumber let NaN through), and name the
//    offending value.
#pragma once

#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdlib>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <utility>

namespace sai::cli {

namespace detail {
inline void collect_extras(CLI::App& app) {
  app.allow_extras();
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) collect_extras(*sub);
}
}  // namespace detail

// The parse with the outcome returned instead of printed (for tools that print errors their own
// way): nullopt when the program should go on, else {exit code, message}; the message is empty
// after --help (already printed to stdout).
inline std::optional<std::pair<int, std::string>> try_parse(CLI::App& app, int argc,
                                                            const char* const* argv) {
  // Extras are collected rather than thrown, so the error names the first one the sai way.
  detail::collect_extras(app);
  try {
    app.parse(argc, argv);
    const auto rest = app.remaining(true);
    if (!rest.empty()) {
      const std::string& first = rest.front();
      return std::pair{
          2, (first.size() > 1 && first[0] == '-' ? "unknown option '" : "unexpected argument '") +
                 first + "'"};
    }
    return std::nullopt;
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();  // the selected subcommand's help, if one was given
    return std::pair{0, std::string{}};
  } catch (const CLI::CallForAllHelp&) {
    std::cout << app.help("", CLI::AppFormatMode::All);
    return std::pair{0, std::string{}};
  } catch (const CLI::Success&) {
    return std::pair{0, std::string{}};
  } catch (const CLI::ParseError& e) {
    return std::pair{2, std::string(e.what())};
  }
}

inline std::optional<int> parse(CLI::App& app, int argc, const char* const* argv) {
  auto r = try_parse(app, argc, argv);
  if (!r) return std::nullopt;
  if (!r->second.empty()) {
    std::cerr << app.get_name() << ": " << r->second << " (see " << app.get_name() << " --help)\n";
  }
  return r->first;
}

namespace detail {
// Whole text as a finite double, else the reason.
inline std::string as_finite(const std::string& text, double& out) {
  const char* s = text.c_str();
  char* end = nullptr;
  out = std::strtod(s, &end);
  if (text.empty() || end == s || *end != '\0') return "'" + text + "' is not a number";
  if (!std::isfinite(out)) return "'" + text + "' is not a finite number";
  return {};
}
inline std::string fmt(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}
}  // namespace detail

// A finite number (no NaN, no Inf).
inline CLI::Validator finite() {
  return CLI::Validator(
      [](std::string& s) {
        double v = 0.0;
        return detail::as_finite(s, v);
      },
      "FINITE", "finite");
}

// A finite number > 0.
inline CLI::Validator positive() {
  return CLI::Validator(
      [](std::string& s) {
        double v = 0.0;
        if (auto e = detail::as_finite(s, v); !e.empty()) return e;
        return v > 0.0 ? std::string{} : "'" + s + "' is not > 0";
      },
      "POSITIVE", "positive");
}

// A finite number >= 0.
inline CLI::Validator non_negative() {
  return CLI::Validator(
      [](std::string& s) {
        double v = 0.0;
        if (auto e = detail::as_finite(s, v); !e.empty()) return e;
        return v >= 0.0 ? std::string{} : "'" + s + "' is not >= 0";
      },
      "NONNEGATIVE", "non_negative");
}

// A finite number in [lo, hi].
inline CLI::Validator in_range(double lo, double hi) {
  return CLI::Validator(
      [lo, hi](std::string& s) {
        double v = 0.0;
        if (auto e = detail::as_finite(s, v); !e.empty()) return e;
        return v >= lo && v <= hi
                   ? std::string{}
                   : "'" + s + "' is outside [" + detail::fmt(lo) + ", " + detail::fmt(hi) + "]";
      },
      "[" + detail::fmt(lo) + " - " + detail::fmt(hi) + "]", "in_range");
}

}  // namespace sai::cli
