// Gaussian linearisation against Monte Carlo, statistic by statistic. The linearisation
// agrees on a statistic when it lies within `margin` (relative) of the Monte Carlo mean
// widened by that mean's 95% half width: the margin is the approximation's own error
// allowed, the half width the sampling error of the reference.
#pragma once
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "linearisation.hpp"
#include "monte_carlo.hpp"

namespace nlh {

struct StatisticComparison {
  std::string name;            // "P_harvest_W", ...
  double linearised = 0, monte_carlo = 0, half_width = 0;
  double relative_difference = 0;   // (linearised - monte_carlo) / |monte_carlo|
  bool agrees = false;
};

struct LinearisationCheck {
  double margin = 0;
  bool agrees = true;
  std::vector<StatisticComparison> statistics;
  /// "z_rms_m off by +42% (margin 10%)" for every statistic that disagrees.
  std::string disagreements() const {
    std::string out;
    char buf[160];
    for (const StatisticComparison& s : statistics) {
      if (s.agrees) continue;
      std::snprintf(buf, sizeof buf, "%s%s off by %+.1f%% (margin %.0f%% + the Monte Carlo interval)",
                    out.empty() ? "" : "; ", s.name.c_str(), 100 * s.relative_difference, 100 * margin);
      out += buf;
    }
    return out;
  }
};

/// Compares the linearisation's powers and rms values with Monte Carlo's; a statistic that is
/// zero in both (no harvested law, say) is left out.
inline LinearisationCheck compare(const LinearisationResult& lin, const MonteCarloResult& mc, double margin = 0.1) {
  LinearisationCheck check;
  check.margin = margin;
  check.agrees = lin.supported && lin.converged;
  const std::pair<const char*, std::pair<double, const Estimate*>> rows[] = {
      {"P_harvest_W", {lin.P_harvest, &mc.P_harvest}},
      {"P_loss_W", {lin.P_loss, &mc.P_loss}},
      {"z_rms_m", {lin.z_rms, &mc.z_rms}},
      {"v_rms_m_s", {lin.v_rms, &mc.v_rms}}};
  for (const auto& [name, values] : rows) {
    const auto& [x, e] = values;
    if (x == 0.0 && e->mean == 0.0) continue;
    StatisticComparison s{name, x, e->mean, e->half_width, 0.0, false};
    s.relative_difference = e->mean != 0.0 ? (x - e->mean) / std::abs(e->mean) : HUGE_VAL;
    s.agrees = std::abs(x - e->mean) <= margin * std::abs(e->mean) + e->half_width;
    check.agrees = check.agrees && s.agrees;
    check.statistics.push_back(s);
  }
  return check;
}

}  // namespace nlh
