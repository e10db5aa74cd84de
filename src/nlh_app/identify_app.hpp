// nlh-identify: fit, diagnose, close the loop (or --validate a fitted model on
// other records), and write DIR/report.json, DIR/fits/<record>.csv and residual
// plots. Everything is computed before anything is written, and every file is
// written to a temporary name and renamed, so bad input leaves no partial report.
#pragma once
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <nlharvest/identify/loop.hpp>
#include <nlharvest/identify/record.hpp>
#include <nlharvest/identify/report.hpp>

#include "atomic_file.hpp"
#include "csv.hpp"
#include "errors.hpp"
#include "parallel.hpp"
#include "plot.hpp"

namespace nlh::app {

using IdModel = nlh::DefaultModel<>;
constexpr const char* report_schema = "nlharvest.identify.report";
constexpr int report_version = 1;

struct IdentifyArgs {
  std::vector<std::string> data;
  std::string out;
  double mass_kg = std::numeric_limits<double>::quiet_NaN();
  std::string model;         // comma-separated start laws
  std::string controller;    // KP,KV,GAIN
  std::string validate;      // report.json of an earlier fit
  unsigned threads = 2;
  bool plots = true;
  std::string memory_laws = "auto";   // laws with internal states as candidates: auto, always, never
};

/// --memory-laws: when the loop tries the friction laws with internal states.
inline IdentifyOptions::MemoryLaws parse_memory_laws(const std::string& s) {
  using ML = IdentifyOptions::MemoryLaws;
  if (s == "auto") return ML::when_needed;
  if (s == "always") return ML::always;
  if (s == "never") return ML::never;
  throw InputError("--memory-laws: '" + s + "' is not one of auto, always, never");
}

inline nlohmann::json num(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); }

inline nlohmann::json errors_json(const ModelErrors& e) {
  return {{"train", num(e.train)},
          {"holdout", num(e.holdout)},
          {"force_train", num(e.force_train)},
          {"force_holdout", num(e.force_holdout)},
          {"simulated_force_train", num(e.sim_force_train)},
          {"simulated_force_holdout", num(e.sim_force_holdout)}};
}
inline nlohmann::json values_json(const std::map<std::string, ParameterEstimate>& p) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [k, v] : p) j[k] = num(v.value);
  return j;
}
inline nlohmann::json se_json(const std::map<std::string, ParameterEstimate>& p) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [k, v] : p) j[k] = num(v.standard_error);
  return j;
}
inline nlohmann::json diagnosis_json(const Diagnosis& g) {
  nlohmann::json recs = nlohmann::json::array();
  for (const auto& r : g.records) {
    nlohmann::json h = nlohmann::json::array();
    for (double x : r.harmonic_N) h.push_back(num(x));
    recs.push_back({{"record", r.record}, {"frequency_hz", num(r.frequency_hz)}, {"amplitude_m", num(r.amplitude_m)},
                    {"k_eq_N_m", num(r.k_eq)}, {"c_eq_N_s_m", num(r.c_eq)}, {"residual_harmonics_N", h},
                    {"odd_N", num(r.odd_N)}, {"even_N", num(r.even_N)},
                    {"output_residual_rms_m", num(r.output_residual_rms_m)}, {"noise_floor_m", num(r.noise_m)}});
  }
  return {{"noise_floor_m", num(g.noise_floor_m)}, {"z_noise_floor_m", num(g.z_noise_floor_m)},
          {"input_noise_floor_m", num(g.input_noise_floor_m)},
          {"output_residual_rms_m", num(g.output_residual_rms_m)}, {"residual_to_noise", num(g.residual_to_noise)},
          {"noise_floor_unknown", g.noise_floor_unknown.empty() ? nlohmann::json(nullptr) : nlohmann::json(g.noise_floor_unknown)},
          {"force_residual_rms_N", num(g.force_residual_rms_N)}, {"odd_harmonic_fraction", num(g.odd_fraction)},
          {"reversal_concentration", num(g.reversal_concentration)},
          {"extreme_concentration", num(g.extreme_concentration)},
          {"k_eq_change_percent", num(g.k_eq_change_percent)}, {"c_eq_change_percent", num(g.c_eq_change_percent)},
          {"amplitude_change_not_applicable",
           g.amplitude_change_not_applicable.empty() ? nlohmann::json() : nlohmann::json(g.amplitude_change_not_applicable)},
          {"records", recs}};
}

inline nlohmann::json residual_surface_json(const ResidualSurface& r) {
  if (!r.note.empty()) return {{"computed", false}, {"note", r.note}, {"sentence", describe(r)}};
  nlohmann::json parts = nlohmann::json::object(), candidates = nlohmann::json::array(), proposed = nlohmann::json::array();
  for (int k = 0; k < symmetry_part_count; ++k)
    parts[symmetry_part_key(k)] = {{"share", num(r.part_share[k])}, {"signal_to_noise", num(r.part_signal_to_noise[k])}};
  for (const auto& c : r.candidates) candidates.push_back({{"law", c.law}, {"share", num(c.share)}, {"parameters", c.parameters}});
  for (const auto& c : proposed_candidates(r)) proposed.push_back({{"law", c.law}, {"share", num(c.share)}});
  return {{"computed", true},
          {"sentence", describe(r)},
          {"grid", {{"bins_z", r.bins_z}, {"bins_v", r.bins_v}, {"z_center_m", num(r.z_center_m)}, {"z_span_m", num(r.z_span_m)},
                    {"v_span_m_s", num(r.v_span_m_s)}, {"cells_filled", r.cells_filled}, {"min_count", r.options.min_count},
                    {"samples", r.samples}, {"samples_outside", r.samples_outside}}},
          {"residual_rms_N", num(r.residual_rms_N)}, {"surface_rms_N", num(r.surface_rms_N)},
          {"missing_rms_N", num(r.missing_rms_N)},
          {"noise_rms_N", num(r.noise_rms_N)}, {"noise_inflation", num(r.noise_inflation)},
          {"signal_to_noise", num(r.signal_to_noise)}, {"beyond_noise", r.beyond_noise},
          {"own_laws_share", num(r.own_laws_share)},
          {"parts", parts},
          {"largest_part", symmetry_part_key(r.largest)},
          {"dominates", r.dominates},
          {"growth", {{"part", symmetry_part_key(r.largest)}, {"axis", r.growth.axis == 'z' ? "z" : "z'"},
                      {"exponent", num(r.growth.exponent)}, {"explained", num(r.growth.explained)}}},
          {"candidates", candidates},
          {"proposed", proposed},
          {"where", {{"reversal_concentration", num(r.reversal_concentration)},
                     {"extreme_concentration", num(r.extreme_concentration)},
                     {"outer_concentration", num(r.outer_concentration)},
                     {"forward_energy_share", num(r.forward_energy_share)},
                     {"forward_sample_share", num(r.forward_sample_share)}}},
          {"memory", {{"function_share", num(r.function_share)}, {"history_share", num(r.history_share)},
                      {"hysteresis_share", num(r.hysteresis_share)}, {"lag_share", num(r.lag_share)},
                      {"history_chance", num(r.history_chance)}}}};
}

/// DIR/<stem>.csv (one row per cell) and, with plots, DIR/<stem>.png: the surface, what the
/// model's own laws leave of it, and that remainder's four symmetry parts.
inline void write_residual_surface(const std::filesystem::path& dir, const std::string& stem, const ResidualSurface& r,
                                   const std::string& which, bool plots) {
  if (!r.note.empty()) return;   // the report says why there is no surface
  AtomicFile f(dir / (stem + ".csv"));
  std::vector<std::string> cols{"z_m", "v_m_s", "count", "F_residual_N", "F_residual_se_N", "F_missing_N"};
  for (int k = 0; k < symmetry_part_count; ++k) cols.push_back("F_" + symmetry_part_key(k) + "_N");
  CsvWriter w(f.stream(), cols, true);
  for (const SurfaceCell& c : r.cells)
    w.row({c.z_m, c.v_m_s, double(c.count), c.F_N, c.se_N, c.missing_N, c.part_N[0], c.part_N[1], c.part_N[2], c.part_N[3]});
  f.commit();
  if (!plots) return;
  const double hz = r.z_span_m / double(r.bins_z), hv = r.v_span_m_s / double(r.bins_v);
  auto panel = [&](const std::string& title, auto value) {
    MapPanel p{title, "z [m]", "z' [m/s]", {}, {}, {}, {}, {}};
    for (const SurfaceCell& c : r.cells)
      if (std::isfinite(value(c))) p.x.push_back(c.z_m), p.y.push_back(c.v_m_s), p.half_dx.push_back(hz),
                                      p.half_dy.push_back(hv), p.value.push_back(value(c));
    return p;
  };
  std::vector<MapPanel> panels{panel("residual force [N], " + which, [](const SurfaceCell& c) { return c.F_N; }),
                               panel("left after re-fitting its own laws [N]", [](const SurfaceCell& c) { return c.missing_N; })};
  for (int k = 0; k < symmetry_part_count; ++k)
    panels.push_back(panel(symmetry_part_key(k) + " part [N], share " + detail::num(100 * r.part_share[k], "%.0f") + "%",
                           [k](const SurfaceCell& c) { return c.part_N[k]; }));
  plot_maps_png(dir / (stem + ".png"), panels, 2, 3);
}

inline nlohmann::json controller_json(const Controller& c) {
  nlohmann::json j = {{"position_gain_N_m", c.position_gain}, {"velocity_gain_N_s_m", c.velocity_gain},
                      {"feedforward_gain_N_s_m", c.feedforward_gain}};
  if (c.kp > 0) j["kp"] = c.kp, j["kv"] = c.kv, j["gain"] = c.gain;   // the cascaded form as given
  return j;
}

/// What make_dataset chose from the data: the cutoffs (re-used by --validate), the sizing of each record.
inline nlohmann::json preprocessing_json(const DataSet& d) {
  nlohmann::json recs = nlohmann::json::array();
  for (const auto& p : d.prepared)
    recs.push_back({{"record", p.record->name}, {"band_edge_hz", num(p.band_hz)},
                    {"characteristic_frequency_hz", num(p.characteristic_hz)}, {"frequency_hz", num(p.f0)},
                    {"fit_window_s", num(p.fit_window_s)}, {"noise_floor_m", num(p.noise_z)}});
  const PreprocessOptions& o = d.preprocessing;
  return {{"method", "one zero-phase 4th-order Butterworth low-pass for every record: z and the excitation beside "
                     "it at derivative_cutoff_hz (velocity and acceleration by central differences), the excitation "
                     "that drives the simulation at drive_cutoff_hz"},
          {"derivative_cutoff_hz", o.cutoff_hz}, {"drive_cutoff_hz", o.drive_cutoff_hz},
          {"cutoff_margin", o.cutoff_margin}, {"bulk_factor", o.bulk_factor}, {"fit_window_cycles", o.fit_window_cycles},
          {"fit_window_min_s", o.fit_window_min_s}, {"records", recs}};
}

inline nlohmann::json data_json(const DataSet& d) {
  nlohmann::json recs = nlohmann::json::array(), train = nlohmann::json::array(), hold = nlohmann::json::array();
  for (const auto& r : d.records) recs.push_back(r.name);
  for (const auto& s : d.train) train.push_back({{"record", d.records[s.record].name}, {"begin", s.begin}, {"end", s.end}});
  for (const auto& s : d.holdout) hold.push_back({{"record", d.records[s.record].name}, {"begin", s.begin}, {"end", s.end}});
  nlohmann::json j = {{"records", recs}, {"train", train}, {"holdout", hold},
                      {"drive", d.drive == Drive::force ? "force" : "base_acceleration"},
                      {"closed_loop", d.closed_loop}, {"m_kg", d.m}, {"mass_known", d.mass_known},
                      {"sample_rate_hz", d.records.front().sample_rate_hz}, {"preprocessing", preprocessing_json(d)},
                      {"controller_identified", d.controller_identified}};
  if (d.closed_loop) j["controller"] = controller_json(d.controller);
  if (d.controller_fit.samples > 0)
    j["controller_fit"] = {{"law", d.controller_fit.feedforward ? "F = Kp (z_ref - z) - Kd z' + Kf z_ref'"
                                                                : "F = Kp (z_ref - z) - Kd z'"},
                           {"position_gain_N_m", num(d.controller_fit.controller.position_gain)},
                           {"velocity_gain_N_s_m", num(d.controller_fit.controller.velocity_gain)},
                           {"feedforward_gain_N_s_m", num(d.controller_fit.controller.feedforward_gain)},
                           {"force_nrmse_percent", num(d.controller_fit.force_nrmse_percent)},
                           {"r2", num(d.controller_fit.r2)},
                           {"pd_force_nrmse_percent", num(d.controller_fit.pd_force_nrmse_percent)},
                           {"samples", d.controller_fit.samples}, {"used", d.controller_identified}};
  return j;
}

inline const char* nrmse_definition() {
  return "NRMSE [%] = 100 sqrt(sum (z_sim - z)^2 / sum (z - mean z)^2), pooled over the samples of the split "
         "(mean per record); force NRMSE: the same for the inverse-model force M z'' + sum f(z, z') on the "
         "filtered motion against the filtered measured force; simulated force (closed loop): the controller "
         "force of the closed-loop simulation against the measured force";
}

/// Writes fits/<record>.csv, residual plots, the residual surfaces (start model: residual_surface.*,
/// final: residual_surface_after.*; either may be absent) and report.json (last) into `out`.
inline void write_outputs(const std::string& out, const DataSet& d, const Evaluation& before, const Evaluation& after,
                          const nlohmann::json& report, bool plots, const ResidualSurface* surface_before = nullptr,
                          const ResidualSurface* surface_after = nullptr) {
  namespace fs = std::filesystem;
  ensure_directory(out);
  ensure_directory(fs::path(out) / "fits");
  std::vector<Series> rb, ra;
  for (std::size_t r = 0; r < d.size(); ++r) {
    const Record& rec = d.records[r];
    AtomicFile f(fs::path(out) / "fits" / (rec.name + ".csv"));
    std::vector<std::string> cols{"t", "z_measured", "z_before", "z_after"};
    if (d.closed_loop) for (const char* c : {"force_measured", "force_before", "force_after"}) cols.push_back(c);
    CsvWriter w(f.stream(), cols);
    for (std::size_t i = 0; i < rec.t.size(); ++i) {
      std::vector<double> row{rec.t[i], rec.z[i], before.simulated[r].z[i], after.simulated[r].z[i]};
      if (d.closed_loop) {
        row.push_back(rec.excitation[i]);
        row.push_back(before.simulated[r].force[i]);
        row.push_back(after.simulated[r].force[i]);
      }
      w.row(row);
    }
    f.commit();
    if (plots && r < 12) {
      Series sb{rec.name, {}, {}, "lines lw 1"}, sa = sb;
      const std::size_t stride = std::max<std::size_t>(1, rec.t.size() / 3000);
      for (std::size_t i = 0; i < rec.t.size(); i += stride) {
        sb.x.push_back(rec.t[i]);
        sb.y.push_back(before.simulated[r].z[i] - rec.z[i]);
        sa.x.push_back(rec.t[i]);
        sa.y.push_back(after.simulated[r].z[i] - rec.z[i]);
      }
      rb.push_back(std::move(sb));
      ra.push_back(std::move(sa));
    }
  }
  if (plots) {
    plot_png(fs::path(out) / "residual_before.png",
             {Panel{"output residual z_{sim} - z, start model", "t [s]", "residual [m]", rb, false, false, "set key outside"}}, 1000, 480);
    plot_png(fs::path(out) / "residual_after.png",
             {Panel{"output residual z_{sim} - z, final model", "t [s]", "residual [m]", ra, false, false, "set key outside"}}, 1000, 480);
  }
  if (surface_before) write_residual_surface(out, "residual_surface", *surface_before, "start model", plots);
  if (surface_after) write_residual_surface(out, "residual_surface_after", *surface_after, "final model", plots);
  write_file_atomically(fs::path(out) / "report.json", report.dump(2) + "\n");
}

inline std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) {
    const auto a = item.find_first_not_of(" \t"), b = item.find_last_not_of(" \t");
    if (a != std::string::npos) out.push_back(item.substr(a, b - a + 1));
  }
  return out;
}

inline Controller parse_controller(const std::string& text) {
  if (text.empty()) return {};
  const auto parts = split_list(text);
  if (parts.size() != 3) throw InputError("--controller: expected KP,KV,GAIN, got '" + text + "'");
  double v[3];
  for (int i = 0; i < 3; ++i) {
    char* end = nullptr;
    v[i] = std::strtod(parts[std::size_t(i)].c_str(), &end);
    if (end != parts[std::size_t(i)].c_str() + parts[std::size_t(i)].size() || !std::isfinite(v[i]) || v[i] <= 0)
      throw InputError("--controller: '" + parts[std::size_t(i)] + "' is not a positive number (expected KP,KV,GAIN)");
  }
  return Controller::cascaded(v[0], v[1], v[2]);
}

inline IdModel model_from_report(const nlohmann::json& j, const char* laws_key, const char* params_key,
                                 const std::string& file, double m) {
  IdModel model;
  model.m = m;
  if (!j.contains("model") || !j["model"].contains(laws_key) || !j.contains(params_key))
    throw InputError(file + ": report lacks model." + laws_key + " or " + params_key);
  for (const auto& n : j["model"][laws_key]) {
    const int i = IdModel::law_index(n.get<std::string>());
    if (i < 0) throw InputError(file + ": unknown law '" + n.get<std::string>() + "' in model." + laws_key);
    model.set_active(std::size_t(i), true);
  }
  for (const auto& [name, value] : j[params_key].items()) {
    if (!value.is_number()) throw InputError(file + ": parameter '" + name + "' in " + params_key + " is not a number");
    if (!model.set_value(name, value.get<double>()))
      throw InputError(file + ": unknown parameter '" + name + "' in " + params_key);
  }
  return model;
}

/// data.<section>.<key> of a report as a positive finite number (0 when absent and optional).
inline double report_positive(const nlohmann::json& section, const std::string& file, const std::string& where,
                              const char* key, bool required) {
  if (!section.contains(key)) {
    if (required) throw InputError(file + ": " + where + "." + key + " is missing");
    return 0.0;
  }
  const nlohmann::json& v = section[key];
  if (!v.is_number() || !std::isfinite(v.get<double>()) || !(v.get<double>() > 0))
    throw InputError(file + ": " + where + "." + key + " must be a positive number, got " + v.dump());
  return v.get<double>();
}

/// The preprocessing a fit used (data.preprocessing), so validation records are filtered alike.
/// A report written before it was stored gives none: then false, and the caller estimates.
inline bool preprocessing_from_report(const nlohmann::json& data, const std::string& file, PreprocessOptions& o) {
  if (!data.contains("preprocessing") || data["preprocessing"].is_array()) return false;   // older report
  const nlohmann::json& p = data["preprocessing"];
  const std::string where = "data.preprocessing";
  if (!p.is_object()) throw InputError(file + ": " + where + " must be an object, got " + p.dump());
  o.cutoff_hz = report_positive(p, file, where, "derivative_cutoff_hz", true);
  o.drive_cutoff_hz = report_positive(p, file, where, "drive_cutoff_hz", true);
  if (const double x = report_positive(p, file, where, "cutoff_margin", false); x > 0) o.cutoff_margin = x;
  if (const double x = report_positive(p, file, where, "bulk_factor", false); x > 0) o.bulk_factor = x;
  if (const double x = report_positive(p, file, where, "fit_window_cycles", false); x > 0) o.fit_window_cycles = x;
  if (const double x = report_positive(p, file, where, "fit_window_min_s", false); x > 0) o.fit_window_min_s = x;
  return true;
}

/// The closed-loop controller a fit used (data.controller): the linear law's gains, or the cascaded
/// kp, kv, gain of reports that only have those.
inline Controller controller_from_report(const nlohmann::json& data, const std::string& file) {
  const nlohmann::json& c = data["controller"];
  const std::string where = "data.controller";
  if (!c.is_object()) throw InputError(file + ": " + where + " must be an object, got " + c.dump());
  if (c.contains("position_gain_N_m")) {
    Controller k;
    k.position_gain = report_positive(c, file, where, "position_gain_N_m", true);
    k.velocity_gain = report_positive(c, file, where, "velocity_gain_N_s_m", true);
    if (c.contains("feedforward_gain_N_s_m")) {
      const nlohmann::json& f = c["feedforward_gain_N_s_m"];
      if (!f.is_number() || !std::isfinite(f.get<double>()))
        throw InputError(file + ": " + where + ".feedforward_gain_N_s_m must be a number, got " + f.dump());
      k.feedforward_gain = f.get<double>();
    }
    return k;
  }
  return Controller::cascaded(report_positive(c, file, where, "kp", true), report_positive(c, file, where, "kv", true),
                              report_positive(c, file, where, "gain", true));
}

/// Data-set options for validating a fit: what the fit derived from its data (mass scale, controller,
/// preprocessing) is taken from the report, so the new records are processed the same way.
inline DataSetOptions validation_options(const nlohmann::json& old, const std::string& file, DataSetOptions dopt,
                                         std::vector<std::string>& notes) {
  try {  // a report edited by hand or from elsewhere: wrong types, missing keys
    if (!old.contains("data") || !old["data"].is_object()) throw InputError(file + ": the report has no 'data' object");
    const nlohmann::json& data = old["data"];
    const double m = data.value("m_kg", 1.0);
    if (!std::isfinite(dopt.mass_kg) && data.value("mass_known", false) && data.value("drive", "") == "base_acceleration")
      dopt.mass_kg = m;
    dopt.identify_controller = false;   // the fit's controller, or open loop as in the fit
    if (!dopt.controller.known() && data.contains("controller")) {
      dopt.controller = controller_from_report(data, file);
      char buf[200];
      std::snprintf(buf, sizeof buf, "closed loop with the fit's controller: Kp = %.6g N/m, Kd = %.6g N s/m, Kf = %.6g N s/m%s",
                    dopt.controller.position_gain, dopt.controller.velocity_gain, dopt.controller.feedforward_gain,
                    data.value("controller_identified", false) ? " (fitted to the training records' force)" : "");
      notes.push_back(buf);
    }
    if (!preprocessing_from_report(data, file, dopt.preprocess))
      notes.push_back("the report does not hold its preprocessing (written by an older nlh-identify): the cutoffs "
                      "were estimated from these records, so they may differ from the fit's");
  } catch (const nlohmann::json::exception& e) {
    throw InputError(file + ": malformed report (" + e.what() + ")");
  }
  return dopt;
}

/// A fitted report (schema and version checked) read from `file`.
inline nlohmann::json read_report(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw InputError(file + ": cannot open the report");
  nlohmann::json old;
  try {
    old = nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(file + ": not valid JSON (" + e.what() + ")");
  }
  if (!old.is_object() || !old.contains("schema") || !old["schema"].is_string() ||
      old["schema"].get<std::string>() != report_schema)
    throw InputError(file + ": not an nlh-identify report (schema is not '" + report_schema + "')");
  if (!old.contains("version") || !old["version"].is_number_integer() || old["version"].get<long>() != report_version)
    throw InputError(file + ": report version " + (old.contains("version") ? old["version"].dump() : "(none)") +
                     " is not this program's version " + std::to_string(report_version) + "; refit with this nlh-identify");
  return old;
}

/// The shooting horizon a report's fit simulated its records with (0: free runs).
inline double shooting_horizon(const nlohmann::json& report, const std::string& file) {
  if (!report.contains("simulation") || !report["simulation"].contains("shooting_horizon_s")) return 0.0;
  const nlohmann::json& h = report["simulation"]["shooting_horizon_s"];
  if (h.is_null()) return 0.0;
  if (!h.is_number() || !(h.get<double>() > 0) || !std::isfinite(h.get<double>()))
    throw InputError(file + ": simulation.shooting_horizon_s must be a positive number or null, got " + h.dump());
  return h.get<double>();
}

/// --validate: the fitted models of a report evaluated on other records, processed as the fit's were.
inline int validate_main(const IdentifyArgs& a, const DataSetOptions& given, std::vector<Record> records) {
  const nlohmann::json old = read_report(a.validate);
  std::vector<std::string> notes{"validation: the fitted models were evaluated on these records without refitting; "
                                 "every record is held-out data (train errors are null)"};
  DataSet d = make_dataset(std::move(records), validation_options(old, a.validate, given, notes), true);
  notes.insert(notes.end(), d.notes.begin(), d.notes.end());
  d.shooting_horizon_s = shooting_horizon(old, a.validate);
  if (d.shooting_horizon_s > 0)
    notes.push_back("records simulated in shooting windows of " + detail::num(d.shooting_horizon_s, "%.3g") +
                    " s, each from the measured state at its start, as in the fit");
  IdModel before, after;
  try {
    before = model_from_report(old, "laws_before", "parameters_before", a.validate, d.m);
    after = model_from_report(old, "laws_after", "parameters_after", a.validate, d.m);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(a.validate + ": malformed report (" + e.what() + ")");
  }
  before.m = after.m = d.m;
  const Evaluation eb = evaluate(before, d, a.threads), ea = evaluate(after, d, a.threads);
  const Diagnosis gb = diagnose(before, d, eb, &d.holdout), ga = diagnose(after, d, ea, &d.holdout);
  const ResidualSurface sa = residual_surface(after, d, equation_error_data(d, d.holdout));
  nlohmann::json rep = old;
  rep["mode"] = "validate";
  rep["validated_report"] = a.validate;
  rep["data"] = data_json(d);
  rep["error_before"] = errors_json(eb.errors);
  rep["error_after"] = errors_json(ea.errors);
  rep["diagnosis_before"] = diagnosis_json(gb);
  rep["diagnosis_after"] = diagnosis_json(ga);
  rep["residual_surface_after"] = residual_surface_json(sa);
  rep.erase("residual_surface_before");   // of the fit's data, not of these records
  rep["steps"] = nlohmann::json::array();
  rep["unexplained_residual"] = ga.residual_to_noise > IdentifyOptions{}.unexplained_ratio;
  rep["notes"] = notes;
  write_outputs(a.out, d, eb, ea, rep, a.plots, nullptr, &sa);
  std::cout << "validated " << a.validate << " on " << d.size() << " record(s)\n";
  for (const auto& n : notes) std::cout << "note: " << n << "\n";
  std::cout << "  start model: " << detail::errors_line(eb.errors) << "\n"
            << "  final model: " << detail::errors_line(ea.errors) << "\n"
            << "  final residual "
            << (ga.noise_floor_unknown.empty() ? detail::num(ga.residual_to_noise, "%.3g") + " x the noise floor"
                                               : "not compared with the noise floor: " + ga.noise_floor_unknown)
            << "\n"
            << "  final model " << describe(sa) << "\n"
            << "wrote " << a.out << "/report.json, " << a.out << "/fits/*.csv\n";
  return 0;
}

inline int identify_main(const IdentifyArgs& a) {
  DataSetOptions dopt;
  dopt.mass_kg = a.mass_kg;
  dopt.controller = parse_controller(a.controller);
  std::vector<Record> records = read_records(a.data);
  if (!a.validate.empty()) return validate_main(a, dopt, std::move(records));

  const DataSet d = make_dataset(std::move(records), dopt);
  IdentifyOptions o;
  if (!a.model.empty() && a.model != "default") {
    o.start_laws = split_list(a.model);
    if (o.start_laws.empty()) throw InputError("--model: no law names in '" + a.model + "'");
    for (const auto& n : o.start_laws)
      if (IdModel::law_index(n) < 0) {
        std::string known;
        for (const auto& k : IdModel::law_names()) known += (known.empty() ? "" : ", ") + k;
        throw InputError("--model: unknown law '" + n + "' (known: " + known + ")");
      }
  }
  o.output_error.threads = a.threads;
  o.memory_laws = parse_memory_laws(a.memory_laws);
  // a line per stage (start, round, candidate) on stderr, in logs too: a long batch job shows where it is
  if (progress_allowed()) o.progress = [](const std::string& line) { std::cerr << line << std::endl; };
  const Identification<IdModel> id = identify<IdModel>(d, o);
  const ResidualSurface &sb = id.surface_before, &sa = id.surface_after;

  nlohmann::json steps = nlohmann::json::array();
  for (const Step& s : id.steps)
    steps.push_back({{"round", s.step}, {"action", s.action}, {"candidate", s.law}, {"replaced", s.replaced},
                     {"starts_tried", s.starts},
                     {"screen_reduction_percent", num(s.screen_reduction_percent)},
                     {"equation_error_reduction_percent", num(s.equation_error_reduction_percent)},
                     {"residual_correlation", num(s.residual_correlation)}, {"refit", s.refit},
                     {"errors", s.refit ? errors_json(s.errors) : nlohmann::json(nullptr)},
                     {"holdout_score", num(s.holdout_score)}, {"delta_bic", num(s.delta_bic)},
                     {"accepted", s.accepted}, {"decision", s.decision},
                     {"parameters", values_json(s.parameters)}, {"standard_errors", se_json(s.parameters)}});
  nlohmann::json starts = nlohmann::json::array();
  for (const StartTrial& t : id.starts)
    starts.push_back({{"name", t.name}, {"initial_nrmse_percent", num(t.initial_nrmse_percent)},
                      {"short_fit_nrmse_percent", num(t.short_fit_nrmse_percent)}, {"chosen", t.chosen}});
  nlohmann::json rep = {
      {"schema", report_schema},
      {"version", report_version},
      {"mode", "identify"},
      {"definitions", {{"nrmse", nrmse_definition()}, {"rule", id.rule}}},
      {"data", data_json(d)},
      {"notes", id.notes},
      {"model", {{"start_laws", o.start_laws}, {"laws_before", id.before.model.active_law_names()},
                 {"laws_after", id.after.model.active_law_names()}}},
      {"simulation", {{"shooting_horizon_s", id.shooting_horizon_s > 0 ? nlohmann::json(id.shooting_horizon_s) : nlohmann::json(nullptr)}}},
      {"start_fit_failed", id.start_fit_failed},
      {"start_fit_failure", id.start_fit_failed ? nlohmann::json(id.start_fit_failure) : nlohmann::json(nullptr)},
      {"starts", starts},
      {"effects_added", id.effects_added},
      {"terms_dropped", id.terms_dropped},
      {"error_before", errors_json(id.before.errors)},
      {"error_after", errors_json(id.after.errors)},
      {"parameters_before", values_json(id.before.parameters)},
      {"parameters_after", values_json(id.after.parameters)},
      {"standard_errors_before", se_json(id.before.parameters)},
      {"standard_errors_after", se_json(id.after.parameters)},
      {"steps", steps},
      {"diagnosis_before", diagnosis_json(id.diagnosis_before)},
      {"diagnosis_after", diagnosis_json(id.diagnosis_after)},
      {"residual_surface_before", residual_surface_json(sb)},
      {"residual_surface_after", residual_surface_json(sa)},
      {"unexplained_residual", id.unexplained_residual},
      {"timing", {{"seconds", id.seconds}, {"simulations", id.simulations}}}};
  write_outputs(a.out, d, id.before.evaluation, id.after.evaluation, rep, a.plots, &sb, &sa);
  std::cout << summary(id, "start model " + describe(sb), "final model " + describe(sa)) << "wrote " << a.out << "/report.json, " << a.out << "/fits/*.csv, " << a.out
            << "/residual_before.png, " << a.out << "/residual_after.png, " << a.out << "/residual_surface{,_after}.{csv,png}\n";
  return 0;
}

}  // namespace nlh::app
