// nlh-paper --out DIR: reproduces the paper's tables and figures as CSV and PNG files
// and prints the tables and a summary. Each section is one job in the list below.
#include <chrono>
#include <iostream>

#include "nlh_app/paper_section2.hpp"
#include "nlh_app/rig_outputs.hpp"

int main(int argc, char** argv) {
  using namespace nlh::app;
  std::string out_dir;
  PaperOptions options;
  return run(
      argc, argv,
      "Reproduces the paper (Simeone et al., Nonlinear damping in an energy harvesting device): Tables 3-4 and "
      "Figures 2-5 by first-harmonic HB, multi-harmonic HB and exact time integration side by side, plus where first-harmonic HB "
      "is wrong (hb_error.*); the ball-screw rig of Sections 3-4 (Figures 8-11, rig.json). Writes CSV and PNG files into DIR.",
      [&](CLI::App& app) {
        app.add_option("--out", out_dir, "output folder (created if missing)")->required();
        app.add_option("--threads", options.threads, "worker threads (default: all cores)");
        app.add_option("--frequency-points", options.frequency_points, "points per frequency curve (Fig 2, 3)")
            ->capture_default_str();
        app.add_option("--level-points", options.level_points, "points per level curve (Fig 4, 5)")
            ->capture_default_str();
        app.add_option("--harmonics", options.harmonics, "harmonics H of the multi-harmonic HB curves")
            ->capture_default_str();
      },
      [&]() -> int {
        options.validate();
        ensure_directory(out_dir);
        const auto start = std::chrono::steady_clock::now();
        // The jobs, in paper order. Each writes its files into the folder and reports to stdout.
        using Job = void (*)(const std::filesystem::path&, const PaperOptions&, std::ostream&);
        const Job jobs[] = {
            &section2::run_section2,
            // Sections 3-4: the ball-screw rig from its physical constants, Figures 8-11, rig.json.
            [](const std::filesystem::path& dir, const PaperOptions& o, std::ostream& out) {
              RigFigureOptions rig_options;
              if (o.threads > 0) rig_options.threads = o.threads;
              out << "\n## Sections 3-4: the ball-screw test rig (fig8..fig11, load_tuning, rig.json)\n\n"
                  << write_rig_outputs(dir, nlh::rig::RigConstants{}, rig_options).summary;
            },
        };
        for (Job job : jobs) job(out_dir, options, std::cout);
        std::cout << "\nnlh-paper: done in "
                  << section2::fixed(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 1)
                  << " s\n";
        return 0;
      });
}
