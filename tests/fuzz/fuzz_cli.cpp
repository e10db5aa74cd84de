// libFuzzer harness of every app's command line. Input: the first line names
// the app (an unknown name picks one by hash), every further line is one
// argument. The apps are compiled with NLH_APP_PARSE_ONLY, so nlh::app::run
// parses the real flag set with CLI11 and reports errors as usual, but does no
// work. A crash, an escaping exception or a sanitizer report is a finding; the
// exit code must be 0 (parsed, or --help) or 2 (a bad flag, reported).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <string>
#include <vector>

struct FuzzApp {
  const char* name;
  int (*main)(int, char**);
};
#include "fuzz_apps.inc"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> lines;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t end = text.find('\n', start);
    lines.push_back(text.substr(start, end == std::string::npos ? std::string::npos : end - start));
    if (end == std::string::npos) break;
    start = end + 1;
  }
  constexpr std::size_t n_apps = sizeof fuzz_apps / sizeof fuzz_apps[0];
  const FuzzApp* app = nullptr;
  for (const FuzzApp& a : fuzz_apps)
    if (lines.front() == a.name) app = &a;
  if (!app) app = &fuzz_apps[std::hash<std::string>{}(lines.front()) % n_apps];
  std::vector<std::string> args{std::string("/fuzz/") + app->name};
  args.insert(args.end(), lines.begin() + 1, lines.end());
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const int code = app->main(int(args.size()), argv.data());
  if (code != 0 && code != 2) {
    std::fprintf(stderr, "fuzz_cli: %s exited %d from parsing alone\n", app->name, code);
    std::abort();
  }
  return 0;
}
