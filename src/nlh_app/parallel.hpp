// Parallel map over indices with a deterministic result order, and progress with
// the time left on stderr: a bar on a terminal; in a log or a pipe, where a
// redrawn bar would be noise, a plain line at most every log_interval_s.
#pragma once
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace nlh::app {

inline unsigned default_threads() { return std::max(1u, std::thread::hardware_concurrency()); }

/// Whether progress may be shown at all (apps' --quiet turns it off).
inline std::atomic<bool>& progress_allowed() {
  static std::atomic<bool> allowed{true};
  return allowed;
}

/// On a terminal "label [#####     ] done/total  elapsed, ~left", redrawn at most five times a
/// second; otherwise "label: done/total done, elapsed, ~left" at most every log_interval_s (a
/// run shorter than that writes nothing). Never with --quiet.
class Progress {
  using Clock = std::chrono::steady_clock;

 public:
  static constexpr double log_interval_s = 30.0;
  Progress(std::size_t total, const char* label)
      : total_(total), label_(label), on_(total > 1 && progress_allowed()), terminal_(::isatty(2) != 0),
        start_(Clock::now()) {}
  void tick() {
    const std::size_t done = ++done_;
    if (!on_) return;
    std::lock_guard<std::mutex> lock(mutex_);
    const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
    const double since = elapsed - std::max(0.0, drawn_at_);
    if (terminal_ ? done < total_ && since < 0.2 : since < log_interval_s) return;
    drawn_at_ = elapsed;
    const double left = elapsed / double(done) * double(total_ - done);
    if (terminal_) {
      const int width = 30, filled = int(width * done / total_);
      std::fprintf(stderr, "\r%s [%.*s%*s] %zu/%zu  %.0f s, ~%.0f s left   ", label_, filled,
                   "##############################", width - filled, "", done, total_, elapsed, left);
      if (done == total_) std::fprintf(stderr, "\n");
    } else {
      std::fprintf(stderr, "%s: %zu/%zu done, %.0f s, ~%.0f s left\n", label_, done, total_, elapsed, left);
    }
    std::fflush(stderr);
  }

 private:
  std::size_t total_;
  const char* label_;
  bool on_, terminal_;
  Clock::time_point start_;
  double drawn_at_ = -1.0;  // s since start of the last redraw
  std::atomic<std::size_t> done_{0};
  std::mutex mutex_;
};

/// results[i] = f(worker_state, i) for i in [0, n); each thread makes its own state with
/// make_state() (e.g. one re-used integrator per thread). The first exception is rethrown.
template <class Result, class MakeState, class F>
std::vector<Result> parallel_map(std::size_t n, unsigned threads, MakeState make_state, F f,
                                 const char* label = "sweep") {
  std::vector<Result> results(n);
  std::atomic<std::size_t> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  Progress progress(n, label);
  auto worker = [&] {
    try {
      auto state = make_state();
      for (std::size_t i; (i = next++) < n;) {
        results[i] = f(state, i);
        progress.tick();
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
      next = n;
    }
  };
  threads = std::max(1u, std::min<unsigned>(threads, unsigned(std::max<std::size_t>(n, 1))));
  std::vector<std::thread> pool;
  for (unsigned t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
  if (error) std::rethrow_exception(error);
  return results;
}

}  // namespace nlh::app
