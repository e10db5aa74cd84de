// Sampled motions and the fixed-step reference for the states of laws with memory along them:
// shared by tests/test_states_along.cpp and bench/bench_states_along.cpp.
#pragma once
#include <nlharvest/law_states.hpp>

#include <array>
#include <cmath>
#include <string>
#include <vector>

namespace nlh::test {

struct Motion {
  std::string name;
  std::vector<double> t, z, v;
};

// Two tones, sampled at fs: reversals of both sharpness kinds (slow and fast).
inline Motion two_tones(const std::string& name, double fs, double duration, double amplitude, double f1, double f2) {
  Motion m{name, {}, {}, {}};
  const double w1 = 2 * M_PI * f1, w2 = 2 * M_PI * f2;
  for (int k = 0; k <= int(duration * fs); ++k) {
    const double t = k / fs;
    m.t.push_back(t);
    m.z.push_back(amplitude * (std::sin(w1 * t) + 0.2 * std::sin(w2 * t + 0.4)));
    m.v.push_back(amplitude * (w1 * std::cos(w1 * t) + 0.2 * w2 * std::cos(w2 * t + 0.4)));
  }
  return m;
}

// The force along the motion from `substeps` fixed SDIRK steps per sample interval.
template <class L>
std::vector<double> reference_force(const L& law, const Motion& m, int substeps) {
  StateStepper<L> stepper(law);
  typename StateStepper<L>::States s;
  typename StateStepper<L>::Sensitivity S{};
  law.rest_state(s.data());
  std::vector<double> F(m.t.size());
  F[0] = law.force(m.z[0], m.v[0], s.data());
  for (std::size_t k = 1; k < m.t.size(); ++k) {
    const double t0 = m.t[k - 1], span = m.t[k] - t0;
    const auto motion = [&](double t) {
      const double a = (t - t0) / span;
      return std::array<double, 2>{m.z[k - 1] + a * (m.z[k] - m.z[k - 1]), m.v[k - 1] + a * (m.v[k] - m.v[k - 1])};
    };
    for (int q = 0; q < substeps; ++q) stepper.step(motion, t0 + q * span / substeps, span / substeps, s, S);
    F[k] = law.force(m.z[k], m.v[k], s.data());
  }
  return F;
}

}  // namespace nlh::test
