// Shared command-line plumbing: every app's main is `return nlh::app::run(argc, argv, setup, body)`,
// so bad flags and bad input all end the same way: one line on stderr naming
// the flag/file/parameter, and a non-zero exit code.
#pragma once
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <nlharvest/cvode.hpp>
#include <nlharvest/force_law.hpp>

#include "errors.hpp"
#include "parallel.hpp"

namespace nlh::app {

/// A number as a message shows it ("0.25", "1e+300").
inline std::string number_text(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

/// The check of a numeric flag value: finite and within `bound`, else an InputError
/// "FLAG: must be > 0, got V" (the library's require_* throw InvalidParameter naming a parameter).
inline double require_flag(const std::string& flag, double v, Bound bound) {
  if (!std::isfinite(v)) throw InputError(flag + ": must be a finite number, got " + number_text(v));
  if (bound == Bound::positive && !(v > 0)) throw InputError(flag + ": must be > 0, got " + number_text(v));
  if (bound == Bound::nonnegative && v < 0) throw InputError(flag + ": must be >= 0, got " + number_text(v));
  return v;
}

/// "MIN:MAX:COUNT", endpoints included, or a single VALUE (COUNT = 1).
inline std::vector<double> parse_range(const std::string& flag, const std::string& text, bool allow_single = true) {
  auto number = [&](const std::string& s) {
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(v))
      throw InputError(flag + ": '" + s + "' is not a finite number (expected MIN:MAX:COUNT)");
    return v;
  };
  const auto a = text.find(':');
  if (a == std::string::npos) {
    if (!allow_single) throw InputError(flag + ": expected MIN:MAX:COUNT, got '" + text + "'");
    return {number(text)};
  }
  const auto b = text.find(':', a + 1);
  if (b == std::string::npos) throw InputError(flag + ": expected MIN:MAX:COUNT, got '" + text + "'");
  const double lo = number(text.substr(0, a)), hi = number(text.substr(a + 1, b - a - 1));
  const std::string count_text = text.substr(b + 1);
  char* end = nullptr;
  const long n = std::strtol(count_text.c_str(), &end, 10);
  if (count_text.empty() || end != count_text.c_str() + count_text.size() || n < 1)
    throw InputError(flag + ": COUNT must be a positive integer, got '" + count_text + "'");
  if (n > 10000000) throw InputError(flag + ": COUNT " + count_text + " is too large (at most 1e7)");
  if (hi < lo) throw InputError(flag + ": empty range, MAX " + std::to_string(hi) + " < MIN " + std::to_string(lo));
  if (n > 1 && hi == lo) throw InputError(flag + ": empty range, MIN = MAX with COUNT > 1");
  if (n == 1 && hi > lo)   // would silently drop MAX
    throw InputError(flag + ": COUNT 1 gives MIN only; use COUNT >= 2 for a range, or a single value");
  std::vector<double> v(static_cast<std::size_t>(n));
  for (long i = 0; i < n; ++i) v[std::size_t(i)] = n == 1 ? lo : lo + (hi - lo) * double(i) / double(n - 1);
  return v;
}

inline std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}
/// The candidate closest to `given` by edit distance, or "" when none is close enough to be a typo.
inline std::string closest_name(const std::string& given, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_distance = std::max<std::size_t>(2, given.size() / 4) + 1;
  for (const std::string& c : candidates) {
    const std::size_t d = edit_distance(given, c);
    if (d < best_distance) best_distance = d, best = c;
  }
  return best;
}

/// "unknown flag '--Omgea' (did you mean --Omega?)" for the first unknown "--flag" in `args` close to a
/// known long flag, else "". CLI11 checks required flags before unknown ones, so a mistyped required
/// flag would otherwise be reported as missing.
inline std::string flag_suggestion(const CLI::App& app, const std::vector<std::string>& args) {
  std::vector<std::string> known;
  for (const CLI::Option* o : app.get_options())
    for (const std::string& name : o->get_lnames()) known.push_back("--" + name);
  for (const std::string& arg : args) {
    if (arg.rfind("--", 0) != 0) continue;
    const std::string given = arg.substr(0, arg.find('='));
    const std::string best = closest_name(given, known);
    if (!best.empty()) return "unknown flag '" + given + "' (did you mean " + best + "?)";
  }
  return "";
}

/// "--Y has no value (it took the flag '--Omega' as its value)" when an option swallowed a known flag, else "".
inline std::string swallowed_flag(const CLI::App& app) {
  for (const CLI::Option* o : app.get_options()) {
    if (o->get_type_size() == 0) continue;   // a switch takes no value
    for (const std::string& value : o->results()) {
      if (value.rfind("--", 0) != 0) continue;
      const std::string name = value.substr(2, value.find('=') == std::string::npos ? std::string::npos : value.find('=') - 2);
      for (const CLI::Option* other : app.get_options())
        for (const std::string& lname : other->get_lnames())
          if (lname == name) return o->get_name() + " has no value (it took the flag '" + value + "' as its value)";
    }
  }
  return "";
}

/// A CLI11 check for a positive number whose message does not print the largest double.
inline CLI::Validator positive_number() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v) || !(v > 0))
          return "must be a positive number, got '" + text + "'";
        return "";
      },
      "POSITIVE");
}

/// Runs an app: `setup` declares flags on the CLI11 app, `body` (any callable returning int) does
/// the work. A template rather than std::function: in the fuzz harness's parse-only build the body
/// is never called, so none of the work it reaches is compiled into code.
template <class Body>
int run(int argc, char** argv, const std::string& description, const std::function<void(CLI::App&)>& setup,
        const Body& body) {
  CLI::App app{description};
  app.name(argc > 0 ? std::string(argv[0]).substr(std::string(argv[0]).find_last_of('/') + 1) : "nlh");
  app.option_defaults()->always_capture_default();   // --help shows every default
  bool quiet = false;
  try {
    setup(app);
    app.add_flag("--quiet", quiet, "no progress on stderr (on a terminal a bar; in a log a line per stage, or every 30 s of a long sweep)");
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string suggestion = swallowed_flag(app);
    if (suggestion.empty()) suggestion = flag_suggestion(app, app.remaining());
    std::cerr << app.get_name() << ": error: " << (suggestion.empty() ? std::string(e.what()) : suggestion)
              << " (see --help)\n";
    return 2;
  }
  if (quiet) progress_allowed() = false;
#ifdef NLH_APP_PARSE_ONLY
  (void)body;
  return 0;  // built into the command-line fuzz harness (tests/fuzz): parse the flags, do no work
#else
  try {
    return body();
  } catch (const InputError& e) {
    std::cerr << app.get_name() << ": error: " << e.what() << "\n";
  } catch (const nlh::InvalidParameter& e) {
    std::cerr << app.get_name() << ": error: " << e.what() << "\n";
  } catch (const nlh::IntegrationError& e) {
    std::cerr << app.get_name() << ": integration failed: " << e.what() << "\n";
    return 3;
  } catch (const std::exception& e) {
    std::cerr << app.get_name() << ": failed: " << e.what() << "\n";
    return 3;
  }
  return 2;
#endif
}

}  // namespace nlh::app
