// Means of independent realisations with 95% confidence intervals: Student's t for a
// mean, and Wilson's score interval for a probability (which stays inside [0, 1] and
// is not empty when no realisation, or every one, exceeded).
#pragma once
#include <algorithm>
#include <cmath>
#include <vector>

namespace nlh {

/// A mean with its 95% confidence interval [mean - half_width, mean + half_width].
struct Estimate {
  double mean = 0.0;
  double half_width = 0.0;
  std::size_t n = 0;   // realisations it is the mean of
  double lower() const { return mean - half_width; }
  double upper() const { return mean + half_width; }
  /// Half width over |mean| (0 for a zero mean that did not vary: nothing left to resolve).
  double relative() const { return mean != 0.0 ? half_width / std::abs(mean) : (half_width == 0.0 ? 0.0 : HUGE_VAL); }
  bool contains(double x) const { return lower() <= x && x <= upper(); }
};

/// The 0.975 quantile of Student's t with `dof` degrees of freedom.
inline double student_t975(std::size_t dof) {
  static const double table[] = {12.706, 4.303, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201,
                                 2.179,  2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080};
  if (dof == 0) return HUGE_VAL;
  if (dof <= 20) return table[dof - 1];
  // Cornish-Fisher expansion about the normal quantile; within 1e-3 beyond the table
  const double z = 1.959964, v = double(dof);
  return z + (z * z * z + z) / (4 * v) + (5 * std::pow(z, 5) + 16 * z * z * z + 3 * z) / (96 * v * v);
}

/// Mean of `x` with the t interval of its standard error.
inline Estimate mean_estimate(const std::vector<double>& x) {
  Estimate e;
  e.n = x.size();
  if (x.empty()) return e;
  double s = 0.0;
  for (double v : x) s += v;
  e.mean = s / double(x.size());
  if (x.size() < 2) {
    e.half_width = HUGE_VAL;
    return e;
  }
  double ss = 0.0;
  for (double v : x) ss += (v - e.mean) * (v - e.mean);
  e.half_width = student_t975(x.size() - 1) * std::sqrt(ss / double(x.size() - 1) / double(x.size()));
  return e;
}

/// sqrt of a mean square, its interval the square roots of the mean square's bounds.
inline Estimate root_of(const Estimate& mean_square) {
  Estimate e = mean_square;
  e.mean = std::sqrt(std::max(0.0, mean_square.mean));
  const double lo = std::sqrt(std::max(0.0, mean_square.lower())), hi = std::sqrt(std::max(0.0, mean_square.upper()));
  e.half_width = std::max(e.mean - lo, hi - e.mean);
  return e;
}

/// A probability estimated as hits / n, with Wilson's 95% score interval [lower, upper].
struct Probability {
  double fraction = 0, lower = 0, upper = 1;
  std::size_t hits = 0, n = 0;
};

inline Probability probability_estimate(std::size_t hits, std::size_t n) {
  Probability e;
  e.hits = hits, e.n = n;
  if (n == 0) return e;
  const double z = 1.959964, p = double(hits) / double(n), N = double(n);
  const double d = 1.0 + z * z / N, centre = (p + z * z / (2 * N)) / d;
  const double half = z * std::sqrt(p * (1 - p) / N + z * z / (4 * N * N)) / d;
  e.fraction = p;
  e.lower = std::max(0.0, centre - half), e.upper = std::min(1.0, centre + half);
  return e;
}

}  // namespace nlh
