// nlh-rig: the ball-screw test rig of Sections 3-4 — derived quantities, the seed's
// printed-vs-computed mismatches, optimal load, Figures 8-11 and rig.json.
#include <cmath>
#include <iostream>
#include <string>

#include "nlh_app/cli.hpp"
#include "nlh_app/rig_outputs.hpp"

int main(int argc, char** argv) {
  nlh::rig::RigConstants rig;
  nlh::app::RigFigureOptions options;
  std::string out_dir, fit_file;
  return nlh::app::run(
      argc, argv, "Ball-screw rig of the seed paper (Sections 3-4): Figures 8-11, load tuning, rig.json",
      [&](CLI::App& app) {
        app.add_option("--out", out_dir, "output folder")->required();
        app.add_option("--m", rig.m, "seismic mass [kg]")->capture_default_str();
        app.add_option("--lead", rig.lead, "ball-screw lead l [m]")->capture_default_str();
        app.add_option("--inertia", rig.reflected_inertia,
                       "J_bs + J_g + J_c [kg m^2] (not printed; default gives M = 12.84 kg)")
            ->capture_default_str();
        app.add_option("--k", rig.k, "spring stiffness [N/m]")->capture_default_str();
        app.add_option("--Kt", rig.Kt, "generator constant [N m/A]")->capture_default_str();
        app.add_option("--Ri", rig.Ri, "internal resistance [ohm]")->capture_default_str();
        app.add_option("--Rl", rig.Rl, "load resistance [ohm]")->capture_default_str();
        app.add_option("--alpha", rig.alpha, "phase factor")->capture_default_str();
        app.add_option("--cm", rig.cm_prime, "mechanical damping c'm [N s/m]")->capture_default_str();
        app.add_option("--fs", rig.fs, "Coulomb friction [N]")->capture_default_str();
        app.add_option("--fit-transmissibility", fit_file,
                       "fit c'm to an open-circuit transmissibility CSV (f_hz,Y_m,Z_m) first; figures use the fit");
        app.add_flag("--fit-fs", options.fit_fs, "with --fit-transmissibility: fit fs too");
        app.add_option("--level-frequency", options.level_frequency_hz,
                       "frequency of Figures 9-11 [Hz] (0 = natural frequency)")
            ->capture_default_str();
        app.add_option("--Y-max", options.Y_max, "largest base amplitude of Figures 9-11 [m]")->capture_default_str();
        app.add_option("--tuning-Y", options.tuning_Y, "base amplitude of the load tuning [m]")->capture_default_str();
        app.add_option("--tuning-f", options.tuning_f_hz, "frequency of the load tuning [Hz] (0 = natural)")
            ->capture_default_str();
        app.add_option("--cubic-c3", options.cubic_c3, "cubic damper of Figure 11 [N s^3/m^3]")
            ->capture_default_str();
        app.add_option("--underdamped-cm", options.underdamped_cm_prime,
                       "c'm of the underdamped variant (Figures 9, 11) [N s/m]")
            ->capture_default_str();
        app.add_option("--underdamped-Rl", options.underdamped_Rl, "Rl of the underdamped variant [ohm]")
            ->capture_default_str();
        app.add_option("--threads", options.threads, "worker threads")->capture_default_str();
      },
      [&] {
        // errors name the flag (the library would name its parameter, e.g. cm_prime for --cm)
        auto need = [](const char* flag, double v, bool positive) {
          if (!std::isfinite(v) || (positive ? !(v > 0) : v < 0))
            throw nlh::InputError(std::string(flag) + ": must be finite and " + (positive ? "> 0" : ">= 0") +
                                  ", got " + std::to_string(v));
        };
        need("--m", rig.m, true);
        need("--lead", rig.lead, true);
        need("--inertia", rig.reflected_inertia, false);
        need("--k", rig.k, true);
        need("--Kt", rig.Kt, false);
        need("--Ri", rig.Ri, false);
        need("--Rl", rig.Rl, true);
        need("--alpha", rig.alpha, true);
        need("--cm", rig.cm_prime, false);
        need("--fs", rig.fs, false);
        need("--level-frequency", options.level_frequency_hz, false);
        need("--Y-max", options.Y_max, true);
        need("--tuning-Y", options.tuning_Y, true);
        need("--tuning-f", options.tuning_f_hz, false);
        need("--cubic-c3", options.cubic_c3, false);
        need("--underdamped-cm", options.underdamped_cm_prime, false);
        need("--underdamped-Rl", options.underdamped_Rl, true);
        if (options.threads < 1) throw nlh::InputError("--threads: must be >= 1");
        if (!fit_file.empty()) options.transmissibility_file = fit_file;
        if (options.fit_fs && fit_file.empty())
          throw nlh::InputError("--fit-fs: needs --fit-transmissibility FILE");
        const auto out = nlh::app::write_rig_outputs(out_dir, rig, options);
        std::cout << out.summary;
        return 0;
      });
}
