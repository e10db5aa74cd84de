// nlh-identify: fit, diagnose, close the loop (or --validate a fitted model on
// other records), and write DIR/report.json, DIR/fits/<record>.csv and residual
// plots. Everything is computed before anything is written, and every file is
// written to a temporary name and renamed, so bad input leaves no partial report.
#pragma once
#include <nlohmann/json.hpp>

#include <cmath>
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
};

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
  return {{"noise_floor_m", num(g.noise_floor_m)},
          {"output_residual_rms_m", num(g.output_residual_rms_m)},
          {"residual_to_noise", num(g.residual_to_noise)},
          {"force_residual_rms_N", num(g.force_residual_rms_N)},
          {"odd_harmonic_fraction", num(g.odd_fraction)},
          {"reversal_concentration", num(g.reversal_concentration)},
          {"extreme_concentration", num(g.extreme_concentration)},
          {"k_eq_change_percent", num(g.k_eq_change_percent)},
          {"c_eq_change_percent", num(g.c_eq_change_percent)},
          {"records", recs}};
}

inline nlohmann::json data_json(const DataSet& d) {
  nlohmann::json recs = nlohmann::json::array(), train = nlohmann::json::array(), hold = nlohmann::json::array();
  for (const auto& r : d.records) recs.push_back(r.name);
  for (const auto& s : d.train) train.push_back({{"record", d.records[s.record].name}, {"begin", s.begin}, {"end", s.end}});
  for (const auto& s : d.holdout) hold.push_back({{"record", d.records[s.record].name}, {"begin", s.begin}, {"end", s.end}});
  nlohmann::json pre = nlohmann::json::array();
  for (const auto& p : d.prepared)
    pre.push_back({{"record", p.record->name}, {"frequency_hz", num(p.f0)}, {"lowpass_cutoff_hz", num(p.cutoff_hz)},
                   {"noise_floor_m", num(p.noise_z)}});
  nlohmann::json j = {{"records", recs}, {"train", train}, {"holdout", hold},
                      {"drive", d.drive == Drive::force ? "force" : "base_acceleration"},
                      {"closed_loop", d.closed_loop}, {"m_kg", d.m}, {"mass_known", d.mass_known},
                      {"sample_rate_hz", d.records.front().sample_rate_hz}, {"preprocessing", pre}};
  if (d.closed_loop) j["controller"] = {{"kp", d.controller.kp}, {"kv", d.controller.kv}, {"gain", d.controller.gain}};
  return j;
}

inline const char* nrmse_definition() {
  return "NRMSE [%] = 100 sqrt(sum (z_sim - z)^2 / sum (z - mean z)^2), pooled over the samples of the split "
         "(mean per record); force NRMSE: the same for the inverse-model force M z'' + sum f(z, z') on the "
         "filtered motion against the filtered measured force; simulated force (closed loop): the controller "
         "force of the closed-loop simulation against the measured force";
}

/// Writes fits/<record>.csv, residual plots and report.json (last) into `out`.
inline void write_outputs(const std::string& out, const DataSet& d, const Evaluation& before, const Evaluation& after,
                          const nlohmann::json& report, bool plots) {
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
  Controller c;
  if (text.empty()) return c;
  const auto parts = split_list(text);
  if (parts.size() != 3) throw InputError("--controller: expected KP,KV,GAIN, got '" + text + "'");
  double v[3];
  for (int i = 0; i < 3; ++i) {
    char* end = nullptr;
    v[i] = std::strtod(parts[std::size_t(i)].c_str(), &end);
    if (end != parts[std::size_t(i)].c_str() + parts[std::size_t(i)].size() || !std::isfinite(v[i]) || v[i] <= 0)
      throw InputError("--controller: '" + parts[std::size_t(i)] + "' is not a positive number (expected KP,KV,GAIN)");
  }
  c.kp = v[0], c.kv = v[1], c.gain = v[2];
  return c;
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

inline int identify_main(const IdentifyArgs& a) {
  DataSetOptions dopt;
  dopt.mass_kg = a.mass_kg;
  dopt.controller = parse_controller(a.controller);
  std::vector<Record> records = read_records(a.data);

  if (!a.validate.empty()) {
    std::ifstream in(a.validate);
    if (!in) throw InputError(a.validate + ": cannot open the report");
    nlohmann::json old;
    try {
      old = nlohmann::json::parse(in);
    } catch (const nlohmann::json::parse_error& e) {
      throw InputError(a.validate + ": not valid JSON (" + e.what() + ")");
    }
    if (!old.is_object() || !old.contains("schema") || !old["schema"].is_string() ||
        old["schema"].get<std::string>() != report_schema)
      throw InputError(a.validate + ": not an nlh-identify report (schema is not '" + report_schema + "')");
    if (!old.contains("version") || !old["version"].is_number_integer() || old["version"].get<long>() != report_version)
      throw InputError(a.validate + ": report version " + (old.contains("version") ? old["version"].dump() : "(none)") +
                       " is not this program's version " + std::to_string(report_version) + "; refit with this nlh-identify");
    IdModel before, after;
    try {  // a report edited by hand or from elsewhere: wrong types, missing keys
      if (!old.contains("data") || !old["data"].is_object())
        throw InputError(a.validate + ": the report has no 'data' object");
      const double m = old["data"].value("m_kg", 1.0);
      if (!std::isfinite(dopt.mass_kg) && old["data"].value("mass_known", false) &&
          old["data"].value("drive", "") == "base_acceleration")
        dopt.mass_kg = m;
      if (!dopt.controller.known() && old["data"].contains("controller")) {
        dopt.controller.kp = old["data"]["controller"]["kp"];
        dopt.controller.kv = old["data"]["controller"]["kv"];
        dopt.controller.gain = old["data"]["controller"]["gain"];
      }
    } catch (const nlohmann::json::exception& e) {
      throw InputError(a.validate + ": malformed report (" + e.what() + ")");
    }
    const DataSet d = make_dataset(std::move(records), dopt, true);
    try {
      before = model_from_report(old, "laws_before", "parameters_before", a.validate, d.m);
      after = model_from_report(old, "laws_after", "parameters_after", a.validate, d.m);
    } catch (const nlohmann::json::exception& e) {
      throw InputError(a.validate + ": malformed report (" + e.what() + ")");
    }
    before.m = after.m = d.m;
    const Evaluation eb = evaluate(before, d, a.threads), ea = evaluate(after, d, a.threads);
    const Diagnosis gb = diagnose(before, d, eb, &d.holdout), ga = diagnose(after, d, ea, &d.holdout);
    nlohmann::json rep = old;
    rep["mode"] = "validate";
    rep["validated_report"] = a.validate;
    rep["data"] = data_json(d);
    rep["error_before"] = errors_json(eb.errors);
    rep["error_after"] = errors_json(ea.errors);
    rep["diagnosis_before"] = diagnosis_json(gb);
    rep["diagnosis_after"] = diagnosis_json(ga);
    rep["steps"] = nlohmann::json::array();
    rep["unexplained_residual"] = ga.residual_to_noise > IdentifyOptions{}.unexplained_ratio;
    rep["notes"] = {"validation: the fitted models were evaluated on these records without refitting; every record "
                    "is held-out data (train errors are null)"};
    write_outputs(a.out, d, eb, ea, rep, a.plots);
    std::cout << "validated " << a.validate << " on " << d.size() << " record(s)\n"
              << "  start model: " << detail::errors_line(eb.errors) << "\n"
              << "  final model: " << detail::errors_line(ea.errors) << "\n"
              << "  final residual " << detail::num(ga.residual_to_noise, "%.3g") << " x the noise floor\n"
              << "wrote " << a.out << "/report.json, " << a.out << "/fits/*.csv\n";
    return 0;
  }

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
  o.progress = [](const std::string& line) { std::cerr << line << "\n"; };
  const Identification<IdModel> id = identify<IdModel>(d, o);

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
      {"unexplained_residual", id.unexplained_residual},
      {"timing", {{"seconds", id.seconds}, {"simulations", id.simulations}}}};
  write_outputs(a.out, d, id.before.evaluation, id.after.evaluation, rep, a.plots);
  std::cout << summary(id) << "wrote " << a.out << "/report.json, " << a.out << "/fits/*.csv, " << a.out
            << "/residual_before.png, " << a.out << "/residual_after.png\n";
  return 0;
}

}  // namespace nlh::app
