// A readable summary of an identification (the app prints it; report.json is
// written by the app, which owns the JSON dependency).
#pragma once
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>

#include "loop.hpp"

namespace nlh {

namespace detail {
inline std::string num(double x, const char* fmt = "%.4g") {
  if (!std::isfinite(x)) return "-";
  char b[64];
  std::snprintf(b, sizeof b, fmt, x);
  return b;
}
inline std::string errors_line(const ModelErrors& e) {
  std::string s = "train " + num(e.train, "%.3f") + "%, held-out " + num(e.holdout, "%.3f") + "%";
  if (std::isfinite(e.force_train) || std::isfinite(e.force_holdout))
    s += "; inverse-model force train " + num(e.force_train, "%.3f") + "%, held-out " + num(e.force_holdout, "%.3f") + "%";
  if (std::isfinite(e.sim_force_train) || std::isfinite(e.sim_force_holdout))
    s += "; simulated force train " + num(e.sim_force_train, "%.3f") + "%, held-out " + num(e.sim_force_holdout, "%.3f") + "%";
  return s;
}
inline std::string parameters_block(const std::map<std::string, ParameterEstimate>& p) {
  std::string s;
  for (const auto& [name, e] : p) s += "    " + name + " = " + num(e.value, "%.6g") + " +- " + num(e.standard_error, "%.2g") + "\n";
  return s;
}
inline std::string diagnosis_block(const Diagnosis& g) {
  std::ostringstream s;
  s << "    output residual rms " << num(g.output_residual_rms_m) << " m";
  if (g.noise_floor_unknown.empty())
    s << " = " << num(g.residual_to_noise, "%.3g") << " x the noise floor (" << num(g.noise_floor_m)
      << " m: z sensor noise " << num(g.z_noise_floor_m) << " m, excitation sensor noise"
      << (g.start_state_noise ? " and the shooting windows' start-state noise" : "") << " through the model "
      << num(g.input_noise_floor_m) << " m)\n";
  else
    s << "; noise floor unknown, at least " << num(g.noise_floor_m) << " m: " << g.noise_floor_unknown << "\n";
  s << "    force residual rms " << num(g.force_residual_rms_N) << " N; odd harmonic share " << num(g.odd_fraction, "%.3f")
    << "; concentration near velocity reversals " << num(g.reversal_concentration, "%.2f")
    << ", near displacement extremes " << num(g.extreme_concentration, "%.2f") << " (1 = uniform)\n";
  if (!g.amplitude_change_not_applicable.empty())
    s << "    equivalent stiffness and damping change with amplitude: does not apply to this record set ("
      << g.amplitude_change_not_applicable << ")\n";
  else
    s << "    equivalent stiffness change smallest -> largest amplitude " << num(g.k_eq_change_percent, "%+.1f")
      << "%, damping " << num(g.c_eq_change_percent, "%+.1f") << "%\n";
  return s.str();
}
}  // namespace detail

/// Multi-line summary: errors and parameters before and after, every step and its decision;
/// `start_surface` / `final_surface` (describe() of the residual surfaces) follow each model's diagnosis.
template <class Model>
std::string summary(const Identification<Model>& id, const std::string& start_surface = "",
                    const std::string& final_surface = "") {
  std::ostringstream s;
  if (id.start_fit_failed) s << "START FIT FAILED: " << id.start_fit_failure << "\n\n";
  s << "NRMSE = 100 rms(z_sim - z) / rms(z - mean z), pooled over samples\n";
  for (const auto& n : id.notes) s << "note: " << n << "\n";
  s << "\nstarts (NRMSE rms over the training records' short windows, as started -> after a short output-error fit):\n";
  for (const StartTrial& t : id.starts)
    s << "  " << t.name << ": " << detail::num(t.initial_nrmse_percent, "%.3f") << "% -> "
      << detail::num(t.short_fit_nrmse_percent, "%.3f") << "%" << (t.chosen ? "  <- chosen" : "") << "\n";
  s << "\nstart model: " << detail::errors_line(id.before.errors) << "\n" << detail::parameters_block(id.before.parameters);
  s << "  diagnosis of the start model:\n" << detail::diagnosis_block(id.diagnosis_before);
  if (!start_surface.empty()) s << "    " << start_surface << "\n";
  int round = -1;
  for (const Step& st : id.steps) {
    if (st.step != round) s << "\nround " << st.step << ":\n", round = st.step;
    s << "  " << st.action << " " << st.law;
    for (std::size_t i = 0; i < st.replaced.size(); ++i) s << (i ? " and " : " in place of ") << st.replaced[i];
    if (std::isfinite(st.screen_reduction_percent) && st.action == "add")
      s << " (short output-error fit: cost reduction " << detail::num(st.screen_reduction_percent, "%.2f")
        << "%; equation-error reduction " << detail::num(st.equation_error_reduction_percent, "%.2f") << "%, residual correlation "
        << detail::num(st.residual_correlation, "%.3f") << ")";
    if (st.refit) s << "\n      " << detail::errors_line(st.errors);
    s << "\n      -> " << st.decision << "\n";
  }
  s << "\nfinal model: " << detail::errors_line(id.after.errors) << "\n" << detail::parameters_block(id.after.parameters);
  s << "  diagnosis of the final model:\n" << detail::diagnosis_block(id.diagnosis_after);
  if (!final_surface.empty()) s << "    " << final_surface << "\n";
  s << "\neffects added: ";
  if (id.effects_added.empty()) s << "none";
  for (std::size_t i = 0; i < id.effects_added.size(); ++i) s << (i ? ", " : "") << id.effects_added[i];
  s << "\nterms dropped: ";
  if (id.terms_dropped.empty()) s << "none";
  for (std::size_t i = 0; i < id.terms_dropped.size(); ++i) s << (i ? ", " : "") << id.terms_dropped[i];
  s << "\nstart fit failed: " << (id.start_fit_failed ? "yes" : "no");
  s << "\nunexplained residual: " << (id.unexplained_residual ? "yes" : "no") << "\nrule: " << id.rule << "\n";
  s << "time " << detail::num(id.seconds, "%.1f") << " s, " << id.simulations << " simulations\n";
  return s.str();
}

}  // namespace nlh
