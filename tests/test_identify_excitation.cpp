// Identification from records of any excitation: the preprocessing picks its
// cutoffs from the spectra (no dominant frequency, no number of cycles), a
// fit's preprocessing is re-used when validating on other records, and a
// closed-loop record without controller gains gets its controller fitted.
#include <catch2/catch.hpp>

#include "support/identify_fixture.hpp"

#include "nlh_app/identify_app.hpp"

#include <chrono>
#include <cmath>
#include <random>
#include <string>
#include <vector>

using namespace nlh;

namespace {
constexpr double fs_hz = 500, M_kg = 1.0, k_N_m = 3948.0, c_N_s_m = 10.0, k3_N_m3 = 2e8;

/// A force-driven record of a Duffing oscillator (M, c, k, k3 above) simulated from (z0, 0) with the
/// sampled force, and what the sensors read: z and the force with white noise. `v_true` gets the velocity.
Record duffing_record(const std::string& name, const std::vector<double>& force, double z0, unsigned seed,
                      std::vector<double>* v_true = nullptr, double noise_z_m = 1e-6, double noise_force_N = 0.01) {
  std::vector<double> t(force.size());
  for (std::size_t i = 0; i < t.size(); ++i) t[i] = double(i) / fs_hz;
  Oscillator<LinearViscous, Forces<LinearSpring, CubicSpring>, SampledForce> osc(
      M_kg, LinearViscous{c_N_s_m}, Forces(LinearSpring{k_N_m}, CubicSpring{k3_N_m3}), SampledForce{SampledSignal(t, force)},
      M_kg);
  IntegrationOptions o;
  o.rtol = 1e-9;
  o.z_scale = 1e-3;
  o.v_scale = 0.06;
  const Trajectory tr = simulate(osc, t, z0, 0.0, o);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  Record r;
  r.name = name;
  r.path = name + ".csv";
  r.drive = Drive::force;
  r.sample_rate_hz = fs_hz;
  r.t = t;
  r.z = tr.z;
  r.excitation = force;
  for (double& z : r.z) z += noise_z_m * gauss(rng);
  for (double& f : r.excitation) f += noise_force_N * gauss(rng);
  if (v_true) *v_true = tr.v;
  return r;
}

/// Sum of equal sines at every 1/T Hz from f_lo to f_hi with random phases, scaled to rms `rms`.
std::vector<double> multisine(double f_lo, double f_hi, double seconds, double rms, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> phase(0, 2 * pi);
  const std::size_t n = std::size_t(seconds * fs_hz);
  std::vector<double> f(n, 0.0);
  for (double fk = f_lo; fk <= f_hi; fk += 1.0 / seconds) {
    const double ph = phase(rng);
    for (std::size_t i = 0; i < n; ++i) f[i] += std::sin(2 * pi * fk * double(i) / fs_hz + ph);
  }
  double s = 0;
  for (double x : f) s += x * x;
  for (double& x : f) x *= rms / std::sqrt(s / double(n));
  return f;
}

double relative_rms_error(const std::vector<double>& estimate, const std::vector<double>& truth, std::size_t skip) {
  double e = 0, s = 0;
  for (std::size_t i = skip; i + skip < truth.size(); ++i) e += std::pow(estimate[i] - truth[i], 2), s += truth[i] * truth[i];
  return std::sqrt(e / s);
}
}  // namespace

TEST_CASE("preprocessing of stepped-sine multisine chirp and free-decay records picks a cutoff above the response band") {
  const double seconds = 8;
  const std::size_t n = std::size_t(seconds * fs_hz);
  struct Kind {
    std::string name;
    std::vector<double> force;
    double z0, highest_hz;   // highest frequency the response is driven at (or rings at)
    double drive_hz;         // highest frequency in the force (0: none)
  };
  std::vector<Kind> kinds;
  {
    std::vector<double> sine(n), chirp(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double t = double(i) / fs_hz, ramp = std::min(1.0, t);
      sine[i] = 2 * ramp * std::sin(2 * pi * 7 * t);
      chirp[i] = 1 * std::sin(2 * pi * (2 * t + 0.5 * (28.0 / seconds) * t * t));   // 2 -> 30 Hz
    }
    kinds.push_back({"stepped_sine_7Hz", sine, 0.0, 3 * 7.0, 7.0});   // the cubic spring's third harmonic
    kinds.push_back({"multisine_2_40Hz", multisine(2, 40, seconds, 2, 5), 0.0, 40.0, 40.0});
    kinds.push_back({"chirp_2_30Hz", chirp, 0.0, 30.0, 30.0});
    kinds.push_back({"free_decay", std::vector<double>(n, 0.0), 2e-3, 10.0, 0.0});
  }
  for (const Kind& k : kinds) {
    std::vector<double> v_true;
    const Record r = duffing_record(k.name, k.force, k.z0, 7, &v_true);
    const PreparedRecord p = preprocess(r);
    const double error = relative_rms_error(p.v, v_true, p.edge);
    WARN(k.name << ": response band " << p.band_hz << " Hz, cutoff " << p.cutoff_hz << " Hz, drive cutoff "
                << p.drive_cutoff_hz << " Hz, characteristic " << p.characteristic_hz << " Hz, fit window "
                << p.fit_window_s << " s, z rms " << p.z_rms << " m, velocity error " << 100 * error << "%");
    CHECK(p.cutoff_hz > k.highest_hz);
    CHECK(p.cutoff_hz <= fs_hz / 5);
    // the drive keeps its own band; a drive of sensor noise alone is filtered like z
    if (k.drive_hz > 0) CHECK(p.drive_cutoff_hz > k.drive_hz);
    else CHECK(p.drive_cutoff_hz == p.cutoff_hz);
    CHECK(error < 0.01);
    CHECK(p.fit_window_s >= 4.0);
  }
}

TEST_CASE("validating on a broadband record re-uses the training preprocessing") {
  // training: a multisine 1-60 Hz; validation: white Gaussian noise whose amplitude grows 5-fold
  const double seconds = 10;
  const Record train = duffing_record("multisine", multisine(1, 60, seconds, 2, 3), 0.0, 1);
  std::vector<double> noise(std::size_t(seconds * fs_hz));
  std::mt19937_64 rng(9);
  std::normal_distribution<double> gauss(0.0, 1.0);
  for (std::size_t i = 0; i < noise.size(); ++i) noise[i] = (1.0 + 4.0 * double(i) / double(noise.size())) * gauss(rng);
  const Record val = duffing_record("growing_noise", noise, 0.0, 2);

  const DataSet d = make_dataset({train});
  IdentifyOptions o;
  o.start_laws = {"linear_damping", "linear_stiffness", "cubic_stiffness"};
  o.max_effects = 0;
  const auto id = identify<DefaultModel<>>(d, o);
  INFO(summary(id));
  CHECK(id.after.parameters.at("cubic_stiffness.k3").value == Approx(k3_N_m3).epsilon(0.02));

  // the app's path: the report's data block -> the validation options -> the validation data set
  const nlohmann::json report = {{"data", app::data_json(d)}};
  std::vector<std::string> notes;
  const DataSetOptions vo = app::validation_options(report, "report.json", {}, notes);
  const DataSet dv = make_dataset({val}, vo, true);
  const DataSet own = make_dataset({val});   // what validation would have chosen by itself
  WARN("training cutoff " << d.preprocessing.cutoff_hz << " Hz (drive " << d.preprocessing.drive_cutoff_hz
                          << " Hz); validation " << dv.preprocessing.cutoff_hz << " Hz (drive "
                          << dv.preprocessing.drive_cutoff_hz << " Hz); the validation record alone would give "
                          << own.preprocessing.cutoff_hz << " Hz");
  CHECK(notes.empty());
  CHECK(dv.preprocessing.cutoff_hz == d.preprocessing.cutoff_hz);
  CHECK(dv.preprocessing.drive_cutoff_hz >= d.preprocessing.drive_cutoff_hz);
  const Evaluation ev = evaluate(id.after.model, dv);
  WARN("held-out NRMSE on the growing-noise record " << ev.errors.holdout << "%");
  CHECK(ev.errors.holdout < 3.0);

  // an older report (preprocessing as a per-record array) still validates, with a note
  nlohmann::json older = report;
  older["data"]["preprocessing"] = nlohmann::json::array();
  notes.clear();
  const DataSetOptions vo_old = app::validation_options(older, "old.json", {}, notes);
  CHECK(vo_old.preprocess.cutoff_hz == 0.0);
  REQUIRE(notes.size() == 1);
  CHECK(notes[0].find("older nlh-identify") != std::string::npos);

  // malformed preprocessing keys: the error names the file and the key
  for (const nlohmann::json& bad : {nlohmann::json("fast"), nlohmann::json(-3.0), nlohmann::json(nullptr)}) {
    nlohmann::json broken = report;
    broken["data"]["preprocessing"]["derivative_cutoff_hz"] = bad;
    try {
      app::validation_options(broken, "broken.json", {}, notes);
      FAIL("accepted derivative_cutoff_hz = " << bad.dump());
    } catch (const InputError& e) {
      CHECK(std::string(e.what()).find("broken.json: data.preprocessing.derivative_cutoff_hz") != std::string::npos);
    }
  }
  nlohmann::json missing = report;
  missing["data"]["preprocessing"].erase("drive_cutoff_hz");
  CHECK_THROWS_WITH(app::validation_options(missing, "m.json", {}, notes),
                    Catch::Contains("m.json: data.preprocessing.drive_cutoff_hz is missing"));
}

TEST_CASE("EMPS closed-loop record without controller gains: the controller is fitted and the loop closes") {
  const auto t0 = std::chrono::steady_clock::now();
  const DataSet d = make_dataset({read_record(NLH_SOURCE_DIR "/tests/data/emps/estimation.csv")});
  // the benchmark's cascaded gains kp 160.18 1/s, kv 243.45 V/(m/s), gtau 35.1507 N/V
  const double Kp = 35.1507 * 243.45 * 160.18, Kd = 35.1507 * 243.45;
  const Controller& c = d.controller;
  INFO("Kp " << c.position_gain << " N/m (benchmark " << Kp << "), Kd " << c.velocity_gain << " N s/m (benchmark "
             << Kd << "), force NRMSE " << d.controller_fit.force_nrmse_percent << "%");
  REQUIRE(d.controller_identified);
  REQUIRE(d.closed_loop);
  CHECK(c.position_gain / c.velocity_gain == Approx(160.18).epsilon(0.01));
  CHECK(c.position_gain == Approx(Kp).epsilon(0.12));
  CHECK(c.velocity_gain == Approx(Kd).epsilon(0.12));
  CHECK(d.controller_fit.force_nrmse_percent < 5.0);
  {  // the report carries the fitted controller, and validation takes it from there
    const nlohmann::json report = {{"data", app::data_json(d)}};
    CHECK(report["data"]["controller_identified"] == true);
    std::vector<std::string> notes;
    const DataSetOptions vo = app::validation_options(report, "report.json", {}, notes);
    CHECK(vo.controller.position_gain == c.position_gain);
    CHECK(vo.controller.velocity_gain == c.velocity_gain);
    CHECK_FALSE(vo.identify_controller);
  }
  IdentifyOptions o;
  o.candidates = {"force_offset"};
  const auto id = identify<DefaultModel<>>(d, o);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  INFO(summary(id));
  WARN("EMPS without --controller: M " << id.after.parameters.at("M").value << " kg, Fv "
                                       << id.after.parameters.at("linear_damping.c1").value << " N s/m, Fc "
                                       << id.after.parameters.at("coulomb_friction.fs").value << " N; Kp "
                                       << c.position_gain << " N/m, Kd " << c.velocity_gain << " N s/m, force NRMSE "
                                       << d.controller_fit.force_nrmse_percent << "%; " << seconds << " s");
  CHECK(id.effects_added == std::vector<std::string>{"force_offset"});
  // the benchmark's inverse-model values (its DATA_EMPS example): M 95.1089 kg, Fv 203.5034 N s/m, Fc 20.3935 N
  CHECK(id.after.parameters.at("M").value == Approx(95.1089).epsilon(0.03));
  CHECK(id.after.parameters.at("linear_damping.c1").value == Approx(203.5034).epsilon(0.03));
  CHECK(id.after.parameters.at("coulomb_friction.fs").value == Approx(20.3935).epsilon(0.03));
}

namespace {
/// The EMPS benchmark's inverse-model values (M, Fv, Fc) as an identified model.
DefaultModel<> emps_inverse_model() {
  DefaultModel<> model;
  model.M = 95.1;
  for (const char* law : {"linear_damping", "coulomb_friction"}) model.set_active(std::size_t(model.law_index(law)), true);
  model.set_value("linear_damping.c1", 203.5);
  model.set_value("coulomb_friction.fs", 20.4);
  return model;
}
}  // namespace

TEST_CASE("EMPS loop simulated across the drive's samples at a loose tolerance: BDF hands back, same answer") {
  // At rtol 1e-5 Dormand-Prince's step reaches the stability limit of the position loop
  // (95 kg, Kp 1.5e6 N/m), its stiffness test fires, and BDF, whose steps the cubic
  // reference's kinks keep short, must hand back (integrate.hpp). Its answer must still be
  // that of the tight simulation, which steps from sample to sample.
  const DataSet d = make_dataset({read_record(NLH_SOURCE_DIR "/tests/data/emps/estimation.csv")});
  REQUIRE(d.closed_loop);
  const DefaultModel<> model = emps_inverse_model();
  const PreparedRecord& p = d.prepared[0];
  using Osc = Oscillator<DefaultModel<>::forces_type, NoForce, RecordDrive>;
  const Osc osc(d.m, model.forces, NoForce{}, d.drive_of[0], model.M);
  IntegrationOptions o;
  o.z_scale = p.z_rms;
  o.v_scale = p.v_rms;
  o.stuck_max_step = p.dt;
  o.rtol = 1e-5;
  o.steps_end_on_drive_samples = false;
  TimeIntegrator<Osc> loose(osc, o);
  o.rtol = 1e-9;
  o.steps_end_on_drive_samples = true;
  TimeIntegrator<Osc> tight(osc, o);
  loose.reset(0.0, p.z[0], p.v[0]);
  tight.reset(0.0, p.z[0], p.v[0]);
  const Record& rec = d.records[0];
  double worst = 0.0;
  for (std::size_t i = 1; i < 9000; i += 15)
    worst = std::max(worst, std::abs(loose.advance_to(rec.t[i])[Z_] - tight.advance_to(rec.t[i])[Z_]));
  WARN("EMPS loop, 9 s at rtol 1e-5 across the samples: " << loose.steps() << " steps, " << loose.hand_overs()
       << " hand-over(s), " << loose.hand_backs() << " hand-back(s); the tight one " << tight.steps()
       << " steps; largest |z - z_tight| = " << worst << " m (z rms " << p.z_rms << " m)");
  CHECK(loose.hand_overs() >= 1);
  CHECK(loose.hand_backs() == loose.hand_overs());
  CHECK(tight.hand_overs() == 0);   // steps from sample to sample stay inside the stability limit
  CHECK(loose.steps() * 5 < tight.steps());
  CHECK(worst < 1e-4 * p.z_rms);
}

TEST_CASE("an identified model's simulation integrates z, v and the live law states only, with the same answer") {
  // Every candidate law with memory sits in the model, switched off: their states are held
  // and left out of the steppers (integrate.hpp, Layout), and simulate() drops the integrals.
  const DataSet d = make_dataset({read_record(NLH_SOURCE_DIR "/tests/data/emps/estimation.csv")});
  const DefaultModel<> model = emps_inverse_model();
  const PreparedRecord& p = d.prepared[0];
  using Osc = Oscillator<DefaultModel<>::forces_type, NoForce, RecordDrive>;
  auto run = [&](const DefaultModel<>& m, bool integrals, int& components) {
    const Osc osc(d.m, m.forces, NoForce{}, d.drive_of[0], m.M);
    IntegrationOptions o;
    o.rtol = 1e-9;
    o.z_scale = p.z_rms;
    o.v_scale = p.v_rms;
    o.stuck_max_step = p.dt;
    o.integrals = integrals;
    TimeIntegrator<Osc> integrator(osc, o);
    integrator.reset(0.0, p.z[0], p.v[0]);
    components = integrator.integrated_components();
    std::vector<double> z;
    for (std::size_t i = 1; i < 4000; i += 10) z.push_back(integrator.advance_to(d.records[0].t[i])[Z_]);
    return z;
  };
  int lean = 0, with_integrals = 0;
  const std::vector<double> a = run(model, false, lean), b = run(model, true, with_integrals);
  CHECK(TimeIntegrator<Osc>::size == 15);
  CHECK(lean == 2);
  CHECK(with_integrals == 8);
  double worst = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::abs(a[i] - b[i]));
  CHECK(worst < 1e-6 * p.z_rms);
  DefaultModel<> lugre = model;   // LuGre in Coulomb's place: its one state is integrated
  lugre.set_active(std::size_t(model.law_index("coulomb_friction")), false);
  lugre.set_active(std::size_t(model.law_index("lugre_friction")), true);
  REQUIRE(lugre.set_value("lugre_friction.fc", 20.4));
  int with_state = 0;
  const std::vector<double> c = run(lugre, false, with_state);
  CHECK(with_state == 3);
  CHECK(std::isfinite(c.back()));
}

namespace {
/// Force-driven multisine records (1-15 Hz, 3 N rms) of the base model m = M = 2.5 kg, c1 3 N s/m,
/// Coulomb 1 N, k 1974 N/m, with the cubic spring k3 added, and the virtual rig's sensor noise.
std::vector<Record> force_multisine_records(double k3, std::size_t records, double seconds, unsigned seed) {
  BroadbandPlan plan;
  plan.kind = ExcitationKind::multisine;
  plan.drive = Drive::force;
  plan.f_min_hz = 1;
  plan.f_max_hz = 15;
  plan.amplitude = 3;
  plan.records = records;
  plan.duration_s = seconds;
  plan.sample_rate_hz = 300;
  plan.ramp_s = 1;
  return virtual_broadband(2.5, 2.5, Forces(LinearViscous{3.0}, CoulombFriction{1.0}),
                           Forces(LinearSpring{1974.0}, CubicSpring{k3}), plan, Noise{}, seed);
}
}  // namespace

TEST_CASE("clean force-driven broadband records: no effect added and no unexplained residual (input noise counted)") {
  const auto t0 = std::chrono::steady_clock::now();
  const DataSet d = make_dataset(force_multisine_records(0.0, 2, 8, 41));
  const auto id = identify<DefaultModel<>>(d);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  INFO(summary(id));
  const Diagnosis& g = id.diagnosis_after;
  WARN("clean force-driven multisine: residual " << g.output_residual_rms_m << " m, floor " << g.noise_floor_m
                                                 << " m (z noise " << g.z_noise_floor_m << " m, force noise through the model "
                                                 << g.input_noise_floor_m << " m), ratio " << g.residual_to_noise << "; "
                                                 << seconds << " s");
  nlh::test::check_nothing_added(id);
  // the force sensor's noise is what the z-only floor missed: counted alone, the verdict fires
  CHECK(g.output_residual_rms_m > IdentifyOptions{}.unexplained_ratio * g.z_noise_floor_m);
  CHECK(g.residual_to_noise < 2.0);
}

TEST_CASE("force-driven broadband records with a missing effect still leave an unexplained residual") {
  // a hardening spring the start model lacks (k3 z^3 is 12% of k z at 5 mm), and no round that could add it
  const DataSet d = make_dataset(force_multisine_records(1e7, 2, 8, 42));
  IdentifyOptions o;
  o.max_effects = 0;
  const auto id = identify<DefaultModel<>>(d, o);
  INFO(summary(id));
  const Diagnosis& g = id.diagnosis_after;
  WARN("force-driven multisine with an undeclared k3 = 1e7 N/m^3: residual " << g.output_residual_rms_m << " m, floor "
                                                                            << g.noise_floor_m << " m, ratio "
                                                                            << g.residual_to_noise);
  CHECK_FALSE(id.start_fit_failed);
  CHECK(id.unexplained_residual);
}
