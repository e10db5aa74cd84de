// Cost and accuracy of integrating the states of the friction laws with memory along a sampled
// motion (detail::add_force_along: the inverse dynamics and equation error of those laws), against
// a fine fixed-step reference (StateStepper, 400 SDIRK substeps per sample interval).
//
//   bench_states_along [--repeats N]   -> CSV on stdout: law, motion, samples, error, time
//
// The laws are the fits the EMPS record's identification tries (the LuGre, Dahl and Maxwell-slip
// trials added beside Coulomb friction and in its place) and a steep Stribeck LuGre; the motions
// two tones at 1 kHz (EMPS-like: slow, large), 200 Hz and 2 kHz (rig-like: small, fast).
#include <nlharvest/nlharvest.hpp>

#include <CLI/CLI.hpp>

#include "support/states_along.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

using namespace nlh;
using namespace nlh::test;

namespace {

template <class L>
void measure(const char* name, const L& law, const Motion& m, int repeats) {
  const std::vector<double> ref = reference_force(law, m, 400);
  std::vector<double> F(m.t.size());
  double best = 1e300;
  for (int r = 0; r < repeats; ++r) {
    std::fill(F.begin(), F.end(), 0.0);
    const auto t0 = std::chrono::steady_clock::now();
    detail::add_force_along(law, m.t, m.z, m.v, F);
    best = std::min(best, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  double e = 0, r2 = 0;
  for (std::size_t i = 0; i < F.size(); ++i) e += (F[i] - ref[i]) * (F[i] - ref[i]), r2 += ref[i] * ref[i];
  std::printf("%s,%s,%zu,%.3e,%.3f\n", name, m.name.c_str(), m.t.size(), std::sqrt(e / r2), best);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Cost and accuracy of the states of friction laws with memory along a sampled motion"};
  int repeats = 5;
  app.add_option("--repeats", repeats, "timed runs per case (the least time is printed)")->check(CLI::Range(1, 1000));
  CLI11_PARSE(app, argc, argv);

  LuGreFriction lugre_added, lugre_in_place, lugre_steep;
  lugre_added.fc = 0.17, lugre_added.fs_excess = 5.27, lugre_added.sigma1 = 123.5, lugre_added.vs = 0.146;
  lugre_added.z_ps = 5.2e-3;
  lugre_in_place.fc = 0.012, lugre_in_place.fs_excess = 18.3, lugre_in_place.sigma1 = 1586;
  lugre_in_place.vs = 0.128, lugre_in_place.z_ps = 7.07e-6;
  lugre_steep.fc = 10, lugre_steep.fs_excess = 16, lugre_steep.sigma1 = 50, lugre_steep.vs = 0.01;
  lugre_steep.z_ps = 1e-5;
  DahlFriction dahl_added, dahl_in_place;
  dahl_added.fc = 4.6, dahl_added.z_ps = 2.3e-4;
  dahl_in_place.fc = 20.4, dahl_in_place.z_ps = 4.7e-6;
  MaxwellSlipFriction<4> maxwell_added, maxwell_stiff;
  maxwell_added.fc = 3.5, maxwell_added.z_ps = 9.5e-4;
  maxwell_stiff.fc = 20, maxwell_stiff.z_ps = 2e-5;

  std::printf("law,motion,samples,force_error_rms_relative,time_ms\n");
  for (const Motion& m : {two_tones("1kHz_0.3+1.1Hz_0.1m", 1000, 25, 0.1, 0.3, 1.1),
                          two_tones("200Hz_5+13Hz_2mm", 200, 25, 2e-3, 5, 13),
                          two_tones("2kHz_40+97Hz_0.5mm", 2000, 5, 5e-4, 40, 97)}) {
    measure("lugre_added", lugre_added, m, repeats);
    measure("lugre_in_place_of_coulomb", lugre_in_place, m, repeats);
    measure("lugre_steep_stribeck", lugre_steep, m, repeats);
    measure("dahl_added", dahl_added, m, repeats);
    measure("dahl_in_place_of_coulomb", dahl_in_place, m, repeats);
    measure("maxwell_slip_added", maxwell_added, m, repeats);
    measure("maxwell_slip_stiff", maxwell_stiff, m, repeats);
  }
  return 0;
}
