// nlh-virtual-rig: writes records from any model, with sensor noise on every
// channel: stepped sine (one CSV per frequency and amplitude) or N realisations
// of a multisine, band-limited noise, chirp, growing noise, free decay, impulse or
// closed-loop (position-controlled) excitation. The model holds every law of
// the list (forces/all.hpp): the short flags and --law set their parameters.
#pragma once
#include <iostream>
#include <string>
#include <vector>

#include <nlharvest/identify/model.hpp>
#include <nlharvest/identify/record.hpp>
#include <nlharvest/identify/virtual_rig.hpp>
#include <nlharvest/simulate.hpp>

#include "atomic_file.hpp"
#include "cli.hpp"
#include "law_flags.hpp"

namespace nlh::app {

namespace rig {
inline std::vector<double> parse_list(const std::string& flag, const std::string& text) {
  if (text.find(':') != std::string::npos) return parse_range(flag, text, false);
  std::vector<double> values;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t comma = text.find(',', start);
    const std::string item = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const auto one = parse_range(flag, item);
    values.push_back(one.front());
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return values;
}
inline std::pair<double, double> parse_pair(const std::string& flag, const std::string& text) {
  const auto v = parse_list(flag, text);
  if (v.size() != 2) throw nlh::InputError(flag + ": expected two comma-separated numbers, got '" + text + "'");
  return {v[0], v[1]};
}

/// Flags of the excitation: which apply depends on --excitation.
struct ExcitationFlags {
  std::string kind = "stepped-sine", drive = "base", frequencies = "1", amplitudes = "0.01", band;
  double amplitude = 0.0, kp = 0.0, kd = 0.0, pulse_width = 0.0;
  std::size_t records = 1;
  double duration = 30.0, rate = 1000.0, ramp = 2.0, distortion = 0.01;
};

/// Refuses a flag given for an excitation kind that does not use it, and a missing required one.
inline void check_flags_for_kind(const CLI::App& app, nlh::ExcitationKind kind) {
  using K = nlh::ExcitationKind;
  const std::string with = " with --excitation " + std::string(nlh::to_string(kind));
  auto given = [&](const char* flag) { return app.get_option(flag)->count() > 0; };
  auto refuse_if_given = [&](const char* flag, const std::string& why) {
    if (given(flag)) throw nlh::InputError(std::string(flag) + ": not used" + with + " (" + why + ")");
  };
  auto require_given = [&](const char* flag, const std::string& what) {
    if (!given(flag)) throw nlh::InputError(std::string(flag) + ": required" + with + " (" + what + ")");
  };
  if (kind == K::stepped_sine) {
    for (const char* f : {"--band-hz", "--amplitude", "--records", "--kp", "--kd"})
      refuse_if_given(f, "stepped sine takes --frequencies-hz and --amplitudes");
    return;
  }
  for (const char* f : {"--frequencies-hz", "--amplitudes", "--distortion"})
    refuse_if_given(f, "only stepped sine takes it; broadband kinds take --band-hz, --amplitude and --records");
  if (kind != K::impulse) refuse_if_given("--pulse-width-s", "only an impulse has a pulse");
  if (kind == K::free_decay) {
    refuse_if_given("--band-hz", "a free decay has no drive");
    require_given("--amplitude", "release displacement [m]");
  } else if (kind == K::impulse) {
    refuse_if_given("--band-hz", "the pulse width sets an impulse's band");
    require_given("--amplitude", "peak of the first pulse: base displacement [m] or force [N]");
    require_given("--pulse-width-s", "duration of the pulse [s]");
  } else {
    require_given("--band-hz", "FMIN,FMAX [Hz]");
    require_given("--amplitude", kind == K::closed_loop ? "rms of the reference z_ref [m]"
                                                        : "rms base displacement [m] or force [N]");
  }
  if (kind == K::closed_loop) {
    require_given("--kp", "controller position gain Kp [N/m]");
    require_given("--kd", "controller velocity gain Kd [N s/m]");
    if (given("--drive") && app.get_option("--drive")->as<std::string>() != "force")
      throw nlh::InputError("--drive: a closed-loop record is force-driven (the controller force); use --drive force");
  } else {
    refuse_if_given("--kp", "only the closed-loop excitation has a controller");
    refuse_if_given("--kd", "only the closed-loop excitation has a controller");
  }
}

/// The flags every excitation kind shares: record length, sampling rate, fade-in.
template <class Plan>
void set_record_timing(Plan& plan, const ExcitationFlags& f) {
  plan.duration_s = f.duration;
  plan.sample_rate_hz = f.rate;
  plan.ramp_s = f.ramp;
}

inline nlh::BroadbandPlan broadband_plan(const ExcitationFlags& f, nlh::ExcitationKind kind) {
  nlh::BroadbandPlan plan;
  plan.kind = kind;
  plan.drive = f.drive == "force" || kind == nlh::ExcitationKind::closed_loop ? nlh::Drive::force
                                                                              : nlh::Drive::base_acceleration;
  if (!f.band.empty()) {
    std::tie(plan.f_min_hz, plan.f_max_hz) = parse_pair("--band-hz", f.band);
    if (!(plan.f_max_hz > plan.f_min_hz) || !(plan.f_min_hz > 0))
      throw nlh::InputError("--band-hz: expected 0 < FMIN < FMAX, got '" + f.band + "'");
  }
  // the flag named in the error, not the plan field
  if (kind == nlh::ExcitationKind::closed_loop) nlh::require_positive("--kp", f.kp), nlh::require_positive("--kd", f.kd);
  if (kind != nlh::ExcitationKind::free_decay) nlh::require_positive("--amplitude", f.amplitude);
  if (kind == nlh::ExcitationKind::impulse) nlh::require_positive("--pulse-width-s", f.pulse_width);
  plan.amplitude = f.amplitude;
  plan.pulse_width_s = f.pulse_width;
  plan.records = f.records;
  set_record_timing(plan, f);
  plan.kp_N_m = f.kp, plan.kd_N_s_m = f.kd;
  return plan;
}

inline nlh::SteppedSinePlan stepped_sine_plan(const ExcitationFlags& f) {
  nlh::SteppedSinePlan plan;
  plan.drive = f.drive == "force" ? nlh::Drive::force : nlh::Drive::base_acceleration;
  plan.frequencies_hz = parse_list("--frequencies-hz", f.frequencies);
  plan.amplitudes = parse_list("--amplitudes", f.amplitudes);
  set_record_timing(plan, f);
  plan.distortion = f.distortion;
  return plan;
}

inline void add_excitation_flags(CLI::App& app, ExcitationFlags& f) {
  app.add_option("--excitation", f.kind,
                 "stepped-sine (default), multisine (random phase, flat), random (band-limited Gaussian), chirp "
                 "(linear sweep), growing-noise, free-decay, impulse (a Hann pulse, then the free decay) or closed-loop "
                 "(position controller)")
      ->check(CLI::IsMember({"stepped-sine", "multisine", "random", "chirp", "growing-noise", "free-decay",
                             "impulse", "closed-loop"}));
  app.add_option("--drive", f.drive, "base (shaker, amplitudes in m) or force (amplitudes in N); closed-loop: force")
      ->check(CLI::IsMember({"base", "force"}));
  app.add_option("--frequencies-hz", f.frequencies, "stepped sine: list F1,F2,... or MIN:MAX:COUNT [Hz]");
  app.add_option("--amplitudes", f.amplitudes, "stepped sine: list or MIN:MAX:COUNT: base displacement [m] or force [N]");
  app.add_option("--distortion", f.distortion, "stepped sine: exciter 2nd/3rd harmonic distortion (relative)");
  app.add_option("--band-hz", f.band, "FMIN,FMAX [Hz]: band of the multisine / noise, chirp sweep, closed-loop reference");
  app.add_option("--amplitude", f.amplitude,
                 "rms base displacement [m] or force [N]; closed-loop: rms of z_ref [m]; chirp: peak; growing-noise: "
                 "final rms; free-decay: release displacement [m]; impulse: peak of the first record's pulse (record i of "
                 "N: (N - i) / N of it)");
  app.add_option("--pulse-width-s", f.pulse_width,
                 "impulse: duration T of the Hann pulse [s]; its spectrum falls to half at 1/T, and the pulse starts "
                 "after a twentieth of the record");
  app.add_option("--records", f.records, "independent realisations (not stepped sine) [count]")
      ->check(CLI::Range(std::size_t(1), std::size_t(1000)));
  app.add_option("--kp", f.kp, "closed-loop controller F = Kp (z_ref - z) - Kd z': Kp [N/m]");
  app.add_option("--kd", f.kd, "closed-loop controller: Kd [N s/m]");
  app.add_option("--duration", f.duration, "record length [s]");
  app.add_option("--sample-rate", f.rate, "sampling rate [Hz]");
  app.add_option("--ramp", f.ramp, "excitation fade-in time [s]");
}

/// The model flags of the rig (SI units); the comma flags set several parameters of one law.
struct ModelFlags {
  double mass = 1.0, effective_mass = 0.0, k = 0.0, c1 = 0.0, c2 = 0.0, c3 = 0.0, k3 = 0.0, fs = 0.0, f0 = 0.0;
  double c_asym = 0.0, k2 = 0.0;
  std::string stribeck, end_stops, dahl, lugre, maxwell_slip;
  std::vector<std::string> laws;       // --law NAME.PARAM=VALUE values
  std::vector<std::string> shorthand;  // "law.param" of the short flags given (a --law naming one is ambiguous)
};

inline void add_model_flags(CLI::App& app, ModelFlags& f, const std::string& law_list);

/// The laws the rig names flags for, in the order their forces are summed (which fixes the records).
template <class... Extra>
using DampingWith = Forces<LinearViscous, QuadraticViscous, CubicViscous, CoulombFriction, StribeckFriction,
                           ForceOffset, AsymmetricDamping, DahlFriction, LuGreFriction, MaxwellSlipFriction<4>,
                           Extra...>;
using Stiffness = Forces<LinearSpring, CubicSpring, EndStops, AsymmetricStiffness>;
/// Every other law of Laws sits after them, default-constructed (no force) until --law sets it.
template <class Laws>
using Damping = apply_t<DampingWith, without_laws_t<Laws, LawList<LinearViscous, QuadraticViscous, CubicViscous,
                                                               CoulombFriction, StribeckFriction, ForceOffset,
                                                               AsymmetricDamping, DahlFriction, LuGreFriction,
                                                               MaxwellSlipFriction<4>, LinearSpring, CubicSpring,
                                                               EndStops, AsymmetricStiffness>>>;

/// The laws of the short flags, then the --law values.
template <class Laws>
std::pair<Damping<Laws>, Stiffness> model_laws(const ModelFlags& f) {
  Damping<Laws> damping;
  Stiffness stiffness;
  auto& d = damping.laws;
  std::get<LinearViscous>(d).c1 = f.c1;
  std::get<QuadraticViscous>(d).c2 = f.c2;
  std::get<CubicViscous>(d).c3 = f.c3;
  std::get<CoulombFriction>(d).fs = f.fs;
  std::get<ForceOffset>(d).f0 = f.f0;
  std::get<AsymmetricDamping>(d).c_a = f.c_asym;
  auto& stribeck = std::get<StribeckFriction>(d);
  stribeck = {0.0, 0.0, 0.01};
  if (!f.stribeck.empty()) std::tie(stribeck.fs_excess, stribeck.vs) = parse_pair("--stribeck", f.stribeck);
  auto& dahl = std::get<DahlFriction>(d);
  if (!f.dahl.empty()) std::tie(dahl.fc, dahl.z_ps) = parse_pair("--dahl", f.dahl);
  if (!f.lugre.empty()) {
    const auto v = parse_list("--lugre", f.lugre);
    if (v.size() != 4 && v.size() != 5)
      throw InputError("--lugre: expected FC,FS_EXCESS,VS,Z_PS[,SIGMA1], got '" + f.lugre + "'");
    std::get<LuGreFriction>(d) = {v[0], v[1], v[2], v[3], v.size() == 5 ? v[4] : 0.0};
  }
  auto& maxwell = std::get<MaxwellSlipFriction<4>>(d);
  if (!f.maxwell_slip.empty()) std::tie(maxwell.fc, maxwell.z_ps) = parse_pair("--maxwell-slip", f.maxwell_slip);
  auto& s = stiffness.laws;
  std::get<LinearSpring>(s).k = f.k;
  std::get<CubicSpring>(s).k3 = f.k3;
  auto& stops = std::get<EndStops>(s);
  stops = {0.0, 1.0};
  if (!f.end_stops.empty()) std::tie(stops.kc, stops.gap) = parse_pair("--end-stops", f.end_stops);
  std::get<AsymmetricStiffness>(s).k2 = f.k2;
  apply_law_settings("--law", f.laws, f.shorthand, [](auto&) {}, damping, stiffness);
  return {damping, stiffness};
}

/// Refuses a negative linear stiffness with nothing that restores at large amplitude (a hardening
/// cubic term or end stops stiffer than -k): its motion is not bounded. k = 0 stays allowed
/// (a mass on dampers and friction, e.g. force-driven).
inline void require_bounded_rig_spring(const Stiffness& stiffness) {
  const auto& s = stiffness.laws;
  const double k = std::get<LinearSpring>(s).k, k3 = std::get<CubicSpring>(s).k3, kc = std::get<EndStops>(s).kc;
  if (k >= 0 || k3 > 0 || k + kc > 0) return;
  throw InputError("--stiffness (linear_stiffness.k) " + number_text(k) + " N/m: a negative linear stiffness needs a hardening cubic "
                   "stiffness --k3 > 0 (or --end-stops with KC > " + number_text(-k) + " N/m), got k3 = " +
                   number_text(k3) + " N/m^3: without it nothing restores at large amplitude, so no motion is bounded");
}

/// Writes the records of the model and excitation the flags give into `out`.
template <class Laws>
void write_rig_records(const ModelFlags& model, const ExcitationFlags& excitation, ExcitationKind kind,
                       const Noise& noise, unsigned seed, const std::string& out) {
  const auto [damping, stiffness] = model_laws<Laws>(model);
  require_positive("--mass", model.mass);
  const double M = model.effective_mass > 0 ? model.effective_mass : model.mass;
  if (model.effective_mass < 0) require_positive("--effective-mass", model.effective_mass);
  // validate all parameters before any work
  Oscillator<Damping<Laws>, Stiffness> check(model.mass, damping, stiffness, HarmonicBase{0, 1, 0}, M);
  require_bounded_rig_spring(stiffness);
  const auto records =
      kind == ExcitationKind::stepped_sine
          ? virtual_stepped_sine(model.mass, M, damping, stiffness, stepped_sine_plan(excitation), noise, seed)
          : virtual_broadband(model.mass, M, damping, stiffness, broadband_plan(excitation, kind), noise, seed);
  ensure_directory(out);
  for (const auto& r : records) {
    AtomicFile file(std::filesystem::path(out) / (r.name + ".csv"));
    file.stream() << "# virtual rig record (generated by nlh-virtual-rig)\n";
    write_record(file.stream(), r);
    file.commit();
  }
  std::cout << "wrote " << records.size() << " records to " << out << "\n";
}
}  // namespace rig

/// The main of nlh-virtual-rig, over the laws of Laws.
template <class Laws = AllLaws>
int virtual_rig_main(int argc, char** argv) {
  rig::ModelFlags model;
  rig::ExcitationFlags excitation;
  Noise noise;
  unsigned seed = 1;
  std::string out;
  CLI::App* parsed = nullptr;
  return run(
      argc, argv,
      "Virtual rig: records (t, z, a_base, y | force, z_ref) from a model, for any excitation kind, with sensor noise",
      [&](CLI::App& app) {
        parsed = &app;
        app.add_option("--out", out, "output folder for the records")->required();
        rig::add_model_flags(app, model, law_parameter_list<Laws>());
        rig::add_excitation_flags(app, excitation);
        app.add_option("--noise-z", noise.z_m, "displacement noise std [m]");
        app.add_option("--noise-a", noise.a_base_m_s2, "base acceleration noise std [m/s^2]");
        app.add_option("--noise-force", noise.force_N, "force noise std [N]");
        app.add_option("--seed", seed, "random seed");
      },
      [&] {
        const ExcitationKind kind = excitation_kind(excitation.kind);
        rig::check_flags_for_kind(*parsed, kind);
        rig::write_rig_records<Laws>(model, excitation, kind, noise, seed, out);
        return 0;
      });
}

namespace rig {
inline void add_model_flags(CLI::App& app, ModelFlags& f, const std::string& law_list) {
  // records which law parameters a short flag set, so --law cannot set them a second time
  auto sets = [&f](std::vector<std::string> parameters) {
    return [&f, parameters](const std::string&) { f.shorthand.insert(f.shorthand.end(), parameters.begin(), parameters.end()); };
  };
  app.add_option("--mass", f.mass, "mass the base accelerates m [kg]");
  app.add_option("--effective-mass", f.effective_mass, "effective moving mass M [kg] (default: the mass)");
  app.add_option("--stiffness", f.k, "linear stiffness k [N/m]")->each(sets({"linear_stiffness.k"}));
  app.add_option("--c1", f.c1, "linear damping [N s/m]")->each(sets({"linear_damping.c1"}));
  app.add_option("--c2", f.c2, "quadratic damping c2 |v| v [N s^2/m^2]")->each(sets({"quadratic_damping.c2"}));
  app.add_option("--c3", f.c3, "cubic damping [N s^3/m^3]")->each(sets({"cubic_damping.c3"}));
  app.add_option("--c-asym", f.c_asym,
                 "asymmetric damping c_a |v| [N s/m]: with --c1, c+ = c1 + c_a (v > 0), c- = c1 - c_a (v < 0)")
      ->each(sets({"asymmetric_damping.c_a"}));
  app.add_option("--k3", f.k3, "cubic stiffness [N/m^3] (< 0: softening)")->each(sets({"cubic_stiffness.k3"}));
  app.add_option("--k2", f.k2, "asymmetric (quadratic) stiffness k2 z^2 [N/m^2]")->each(sets({"asymmetric_stiffness.k2"}));
  app.add_option("--fs", f.fs, "Coulomb friction [N]")->each(sets({"coulomb_friction.fs"}));
  app.add_option("--stribeck", f.stribeck, "Stribeck friction excess over Coulomb and velocity scale: FS_EXCESS,VS [N, m/s]")
      ->each(sets({"stribeck_friction.fs_excess", "stribeck_friction.vs"}));
  app.add_option("--offset", f.f0, "constant force offset while sliding (asymmetric friction) [N]")
      ->each(sets({"force_offset.f0"}));
  app.add_option("--end-stops", f.end_stops, "end stops: KC,GAP [N/m, m]")->each(sets({"end_stops.kc", "end_stops.gap"}));
  app.add_option("--dahl", f.dahl, "Dahl friction (pre-sliding): FC,Z_PS [N, m], sigma = FC / Z_PS")
      ->each(sets({"dahl_friction.fc", "dahl_friction.z_ps"}));
  app.add_option("--lugre", f.lugre,
                 "LuGre friction: FC,FS_EXCESS,VS,Z_PS[,SIGMA1] [N, N, m/s, m, N s/m], sigma0 = (FC + FS_EXCESS) / Z_PS")
      ->each(sets({"lugre_friction.fc", "lugre_friction.fs_excess", "lugre_friction.vs", "lugre_friction.z_ps",
                   "lugre_friction.sigma1"}));
  app.add_option("--maxwell-slip", f.maxwell_slip, "Maxwell-slip friction, 4 elements: FC,Z_PS [N, m]")
      ->each(sets({"maxwell_slip_friction.fc", "maxwell_slip_friction.z_ps"}));
  app.add_option("--law", f.laws,
                 "NAME.PARAM=VALUE (repeatable): a parameter of any law; the short flags above set the same "
                 "parameters. Laws and parameters: " + law_list);
}
}  // namespace rig

}  // namespace nlh::app
