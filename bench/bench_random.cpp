// Random vibration: CPU time of a Monte Carlo realisation and of a Gaussian linearisation,
// and the realisations Monte Carlo needs for a given precision, for the models nlh-random's
// README examples use (m = M = 1 kg, a 2 Hz linear spring, 5% viscous damping, white base
// acceleration G0 = 0.01 (m/s^2)^2/Hz on 0.05-40 Hz, records of 100 s after 20 s). One
// thread, CPU time of this thread. Prints a Markdown table. Not run by bench/run.
//   build/bench/bench_random [precision]
#include <time.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include <nlharvest/random.hpp>

using namespace nlh;

namespace {
double cpu_s() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

template <class Osc>
void row(const char* name, const Osc& osc, double precision) {
  const Psd psd = band_limited_white(0.01, 0.05, 40.0);
  MonteCarloOptions o;
  o.relative_precision = precision;
  o.max_realisations = 400;
  LinearisationOptions lo;
  lo.period_s = o.transient_s + o.duration_s;
  const double t0 = cpu_s();
  const LinearisationResult lin = gaussian_linearisation(osc, psd, lo);
  const double t1 = cpu_s();
  if (lin.converged) o.scale_tolerances(lin.z_rms, lin.v_rms, lin.P_harvest + lin.P_loss);
  const MonteCarloResult mc = monte_carlo(osc, psd, o);
  const double t2 = cpu_s();
  char lin_ms[48];
  std::snprintf(lin_ms, sizeof lin_ms, "%.1f", 1e3 * (t1 - t0));
  std::printf("| %s | %s | %zu%s | %.3f | %s |\n", name, mc.integrator.c_str(), mc.realisations,
              mc.precision_reached ? "" : " (not reached)", (t2 - t1) / double(mc.realisations),
              lin.supported ? lin_ms : "unsupported (internal states)");
}
}  // namespace

int main(int argc, char** argv) {
  const double precision = argc > 1 ? std::atof(argv[1]) : 0.02;
  const double m = 1, M = 1, wn = 2 * pi * 2, c = 2 * 0.05 * wn * M, k = M * wn * wn;
  using Base = SampledBaseAcceleration;
  std::printf("| model | integrator | realisations for %g | CPU s per realisation | linearisation CPU ms |\n", precision);
  std::printf("|---|---|---|---|---|\n");
  row("linear", Oscillator<LinearViscous, LinearSpring, Base>(m, LinearViscous{c}, LinearSpring{k}, {}, M), precision);
  row("Duffing k3 = 4e6 N/m^3",
      Oscillator<LinearViscous, Forces<LinearSpring, CubicSpring>, Base>(
          m, LinearViscous{c}, Forces(LinearSpring{k}, CubicSpring{4e6}), {}, M),
      precision);
  row("bistable k3 = 3e5 N/m^3",
      Oscillator<LinearViscous, Forces<LinearSpring, CubicSpring>, Base>(
          m, LinearViscous{c}, Forces(LinearSpring{-k}, CubicSpring{3e5}), {}, M),
      precision);
  row("Coulomb fs = 0.5 N, exact stick-slip",
      Oscillator<Forces<LinearViscous, CoulombFriction>, LinearSpring, Base>(
          m, Forces(LinearViscous{c}, CoulombFriction{0.5}), LinearSpring{k}, {}, M),
      precision);
  row("Dahl fc = 0.3 N", Oscillator<Forces<LinearViscous, DahlFriction>, LinearSpring, Base>(
                             m, Forces(LinearViscous{c}, DahlFriction{0.3}), LinearSpring{k}, {}, M),
      precision);
  return 0;
}
