// Shared set-ups of the tests on virtual-rig records: the rig's base model (the truth the
// identification tests must recover) and stepped-sine plans. Header-only, so the tests
// that only simulate records need not link the identification solvers.
#pragma once
#include <nlharvest/simulate.hpp>
#include <nlharvest/identify/virtual_rig.hpp>

#include <map>
#include <string>
#include <utility>
#include <vector>

namespace nlh::test {
/// The virtual rig's base model: m, M [kg], k [N/m], linear damping c1 [N s/m], Coulomb level fs [N].
inline constexpr double m_true = 2.0, M_true = 2.5, k_true = 1974.0, c1_true = 3.0, fs_true = 1.0;

/// The base model's damping side: linear viscous damping and Coulomb friction.
inline Forces<LinearViscous, CoulombFriction> base_damping() {
  return Forces(LinearViscous{c1_true}, CoulombFriction{fs_true});
}

/// The base model's parameters under the names the identification reports them by.
inline const std::map<std::string, double>& base_parameters() {
  static const std::map<std::string, double> parameters{
      {"M", M_true}, {"linear_damping.c1", c1_true}, {"coulomb_friction.fs", fs_true}, {"linear_stiffness.k", k_true}};
  return parameters;
}

/// A base-driven stepped-sine plan: one record per (frequency, base displacement amplitude).
inline SteppedSinePlan stepped_sine_plan(std::vector<double> frequencies_hz, std::vector<double> amplitudes_m,
                                         double duration_s, double sample_rate_hz, double ramp_s) {
  SteppedSinePlan plan;
  plan.frequencies_hz = std::move(frequencies_hz);
  plan.amplitudes = std::move(amplitudes_m);
  plan.duration_s = duration_s;
  plan.sample_rate_hz = sample_rate_hz;
  plan.ramp_s = ramp_s;
  return plan;
}

/// Stepped-sine records of the base model with `extra` added to its spring side.
template <class Extra>
std::vector<Record> base_rig_records(const Extra& extra, const SteppedSinePlan& plan, unsigned seed) {
  return virtual_stepped_sine(m_true, M_true, base_damping(), Forces(LinearSpring{k_true}, extra), plan, Noise{}, seed);
}
}  // namespace nlh::test
