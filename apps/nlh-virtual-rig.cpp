// nlh-virtual-rig: writes stepped-sine records (one CSV per frequency and
// amplitude) from any model, with sensor noise on every channel.
#include <nlharvest/nlharvest.hpp>

#include "nlh_app/atomic_file.hpp"
#include "nlh_app/cli.hpp"

#include <iostream>

namespace {
std::vector<double> parse_list(const std::string& flag, const std::string& text) {
  if (text.find(':') != std::string::npos) return nlh::app::parse_range(flag, text, false);
  std::vector<double> values;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t comma = text.find(',', start);
    const std::string item = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const auto one = nlh::app::parse_range(flag, item);
    values.push_back(one.front());
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return values;
}
std::pair<double, double> parse_pair(const std::string& flag, const std::string& text) {
  const auto v = parse_list(flag, text);
  if (v.size() != 2) throw nlh::InputError(flag + ": expected two comma-separated numbers, got '" + text + "'");
  return {v[0], v[1]};
}
}  // namespace

int main(int argc, char** argv) {
  double mass = 1.0, effective_mass = 0.0, k = 0.0, c1 = 0.0, c2 = 0.0, c3 = 0.0, k3 = 0.0, fs = 0.0, f0 = 0.0;
  double duration = 30.0, rate = 1000.0, ramp = 2.0, distortion = 0.01;
  nlh::Noise noise;
  unsigned seed = 1;
  std::string out, frequencies = "1", amplitudes = "0.01", stribeck, end_stops, drive = "base";
  std::string dahl, lugre, maxwell_slip;
  return nlh::app::run(
      argc, argv, "Virtual rig: stepped-sine records (t, z, a_base, y | force) from a model, with sensor noise",
      [&](CLI::App& app) {
        app.add_option("--out", out, "output folder for the records")->required();
        app.add_option("--mass", mass, "mass the base accelerates m [kg]");
        app.add_option("--effective-mass", effective_mass, "effective moving mass M [kg] (default: the mass)");
        app.add_option("--stiffness", k, "linear stiffness k [N/m]");
        app.add_option("--c1", c1, "linear damping [N s/m]");
        app.add_option("--c2", c2, "quadratic damping c2 |v| v [N s^2/m^2]");
        app.add_option("--c3", c3, "cubic damping [N s^3/m^3]");
        app.add_option("--k3", k3, "cubic stiffness [N/m^3]");
        app.add_option("--fs", fs, "Coulomb friction [N]");
        app.add_option("--stribeck", stribeck, "Stribeck friction excess over Coulomb and velocity scale: FS_EXCESS,VS [N, m/s]");
        app.add_option("--offset", f0, "constant force offset while sliding (asymmetric friction) [N]");
        app.add_option("--end-stops", end_stops, "end stops: KC,GAP [N/m, m]");
        app.add_option("--dahl", dahl, "Dahl friction (pre-sliding): FC,Z_PS [N, m], sigma = FC / Z_PS");
        app.add_option("--lugre", lugre,
                       "LuGre friction: FC,FS_EXCESS,VS,Z_PS[,SIGMA1] [N, N, m/s, m, N s/m], sigma0 = (FC + FS_EXCESS) / Z_PS");
        app.add_option("--maxwell-slip", maxwell_slip, "Maxwell-slip friction, 4 elements: FC,Z_PS [N, m]");
        app.add_option("--drive", drive, "base (shaker, amplitudes in m) or force (amplitudes in N)")
            ->check(CLI::IsMember({"base", "force"}));
        app.add_option("--frequencies-hz", frequencies, "list F1,F2,... or MIN:MAX:COUNT [Hz]");
        app.add_option("--amplitudes", amplitudes, "list or MIN:MAX:COUNT: base displacement [m] or force [N]");
        app.add_option("--duration", duration, "record length [s]");
        app.add_option("--sample-rate", rate, "sampling rate [Hz]");
        app.add_option("--ramp", ramp, "excitation fade-in time [s]");
        app.add_option("--distortion", distortion, "exciter 2nd/3rd harmonic distortion (relative)");
        app.add_option("--noise-z", noise.z_m, "displacement noise std [m]");
        app.add_option("--noise-a", noise.a_base_m_s2, "base acceleration noise std [m/s^2]");
        app.add_option("--noise-force", noise.force_N, "force noise std [N]");
        app.add_option("--seed", seed, "random seed");
      },
      [&] {
        nlh::SteppedSinePlan plan;
        plan.drive = drive == "force" ? nlh::Drive::force : nlh::Drive::base_acceleration;
        plan.frequencies_hz = parse_list("--frequencies-hz", frequencies);
        plan.amplitudes = parse_list("--amplitudes", amplitudes);
        plan.duration_s = duration;
        plan.sample_rate_hz = rate;
        plan.ramp_s = ramp;
        plan.distortion = distortion;
        nlh::StribeckFriction stribeck_law{0.0, 0.0, 0.01};
        if (!stribeck.empty()) std::tie(stribeck_law.fs_excess, stribeck_law.vs) = parse_pair("--stribeck", stribeck);
        nlh::EndStops stops{0.0, 1.0};
        if (!end_stops.empty()) std::tie(stops.kc, stops.gap) = parse_pair("--end-stops", end_stops);
        nlh::DahlFriction dahl_law;
        if (!dahl.empty()) std::tie(dahl_law.fc, dahl_law.z_ps) = parse_pair("--dahl", dahl);
        nlh::LuGreFriction lugre_law;
        if (!lugre.empty()) {
          const auto v = parse_list("--lugre", lugre);
          if (v.size() != 4 && v.size() != 5)
            throw nlh::InputError("--lugre: expected FC,FS_EXCESS,VS,Z_PS[,SIGMA1], got '" + lugre + "'");
          lugre_law = {v[0], v[1], v[2], v[3], v.size() == 5 ? v[4] : 0.0};
        }
        nlh::MaxwellSlipFriction<4> maxwell_law;
        if (!maxwell_slip.empty()) std::tie(maxwell_law.fc, maxwell_law.z_ps) = parse_pair("--maxwell-slip", maxwell_slip);
        auto damping = nlh::Forces(nlh::LinearViscous{c1}, nlh::QuadraticViscous{c2}, nlh::CubicViscous{c3},
                                         nlh::CoulombFriction{fs}, stribeck_law, nlh::ForceOffset{f0},
                                         dahl_law, lugre_law, maxwell_law);
        auto stiffness = nlh::Forces(nlh::LinearSpring{k}, nlh::CubicSpring{k3}, stops);
        nlh::require_positive("--mass", mass);
        const double M = effective_mass > 0 ? effective_mass : mass;
        if (effective_mass < 0) nlh::require_positive("--effective-mass", effective_mass);
        // validate all parameters before any work
        nlh::Oscillator<decltype(damping), decltype(stiffness)> check(mass, damping, stiffness, nlh::HarmonicBase{0, 1, 0}, M);
        const auto records = nlh::virtual_stepped_sine(mass, M, damping, stiffness, plan, noise, seed);
        nlh::app::ensure_directory(out);
        for (const auto& r : records) {
          nlh::app::AtomicFile file(std::filesystem::path(out) / (r.name + ".csv"));
          file.stream() << "# virtual rig record (generated by nlh-virtual-rig)\n";
          nlh::write_record(file.stream(), r);
          file.commit();
        }
        std::cout << "wrote " << records.size() << " records to " << out << "\n";
        return 0;
      });
}
