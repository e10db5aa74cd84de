// Shared command-line plumbing: every app's main is `return nlh::app::run(argc, argv, setup, body)`,
// so bad flags and bad input all end the same way: one line on stderr naming
// the flag/file/parameter, and a non-zero exit code.
#pragma once
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdlib>
#include <functional>
#include <iostream>
#include <string>
#include <vector>

#include <nlharvest/cvode.hpp>
#include <nlharvest/force_law.hpp>

#include "errors.hpp"

namespace nlh::app {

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
  std::vector<double> v(static_cast<std::size_t>(n));
  for (long i = 0; i < n; ++i) v[std::size_t(i)] = n == 1 ? lo : lo + (hi - lo) * double(i) / double(n - 1);
  return v;
}

/// Runs an app: `setup` declares flags on the CLI11 app, `body` does the work.
inline int run(int argc, char** argv, const std::string& description,
               const std::function<void(CLI::App&)>& setup, const std::function<int()>& body) {
  CLI::App app{description};
  app.name(argc > 0 ? std::string(argv[0]).substr(std::string(argv[0]).find_last_of('/') + 1) : "nlh");
  try {
    setup(app);
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << app.get_name() << ": error: " << e.what() << " (see --help)\n";
    return 2;
  }
#ifdef NLH_APP_PARSE_ONLY
  return 0;  // built into the command-line fuzz harness (tests/fuzz): parse the flags, do no work
#endif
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
}

}  // namespace nlh::app
