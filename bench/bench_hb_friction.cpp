// Harmonic convergence of multi-harmonic HB with friction against exact
// stick-slip time integration, in a stick-slip band (Lin +
// Coulomb: m 1, k 4 pi^2, c1 1.343 harvested, fs 1; Omega = 1, Y 0.026..0.040
// in 15 points, and Y = 0.246, Omega 0.36..0.70 in 18 points), with the CPU time
// per HB point (solve from the first-harmonic start, stability included).
// Exact friction reports Z of the stick-slip motion (multi_harmonic.hpp,
// stick_slip_extent); the "series Z" column is the half peak-to-peak of the
// truncated Fourier series itself. A second table varies the AFT samples per
// harmonic at H = 15.
//   bench_hb_friction [out.csv]   prints Markdown tables; the CSV has every point.
#include <nlharvest/harmonic_balance.hpp>
#include <nlharvest/simulate.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <string>
#include <vector>

namespace {
using namespace nlh;
constexpr double m1 = 1.0, wn = 2.0 * pi, k1 = m1 * wn * wn;

auto lin_coulomb(double Omega, double Y) {
  return Oscillator(m1, Forces(LinearViscous{1.343, Power::harvested}, CoulombFriction{1.0}), LinearSpring{k1},
                    HarmonicBase{Y, Omega * wn, 0.0});
}
struct Point {
  double Omega, Y;
  SteadyState exact;
};
std::vector<Point> band() {
  std::vector<Point> pts;
  for (int i = 0; i < 15; ++i) pts.push_back({1.0, 0.026 + 0.001 * i, {}});
  for (int i = 0; i < 18; ++i) pts.push_back({0.36 + 0.02 * i, 0.246, {}});
  SteadyStateOptions o;
  o.integration.rtol = 1e-10;
  o.settle_tol = 1e-10;
  for (Point& p : pts) p.exact = steady_state(lin_coulomb(p.Omega, p.Y), o);
  return pts;
}
double cpu_seconds() { return double(std::clock()) / CLOCKS_PER_SEC; }
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}
double worst(const std::vector<double>& v) { return v.empty() ? NAN : *std::max_element(v.begin(), v.end()); }
// half peak-to-peak of the truncated series of s, on a fine grid
double series_amplitude(const PeriodicSolution& s) {
  double hi = -INFINITY, lo = INFINITY;
  for (int j = 0; j < 8192; ++j) {
    const double z = series_at(s.coefficients, 2.0 * pi * j / 8192).z;
    hi = std::max(hi, z);
    lo = std::min(lo, z);
  }
  return 0.5 * (hi - lo);
}
struct Errors {
  std::vector<double> Z, Zseries, P;
  int failed = 0, points = 0;
  double cpu = 0.0;
};
Errors errors_of(const std::vector<Point>& pts, int H, HbFriction friction, int samples_per_harmonic, std::FILE* csv) {
  Errors e;
  for (const Point& p : pts) {
    if (p.exact.stick_fraction <= 0.0) continue;  // the band: points where the exact motion sticks
    ++e.points;
    MultiHarmonicOptions o;
    o.harmonics = H;
    o.friction = friction;
    o.time_samples = samples_per_harmonic * H;
    const double t0 = cpu_seconds();
    try {
      const PeriodicSolution s = solve_multi_harmonic(lin_coulomb(p.Omega, p.Y), o);
      const double dt = cpu_seconds() - t0;
      e.cpu += dt;
      e.Z.push_back(std::abs(s.Z - p.exact.Z) / p.exact.Z);
      e.Zseries.push_back(std::abs(series_amplitude(s) - p.exact.Z) / p.exact.Z);
      e.P.push_back(std::abs(s.P_harvest - p.exact.P_harvest) / p.exact.P_harvest);
      if (csv)
        std::fprintf(csv, "%s,%d,%d,%.4f,%.4f,%.10g,%.10g,%.6g,%.6g,%.10g,%.10g,%.6g,%.4f,%.4f,%.4f\n",
                     friction == HbFriction::tanh ? "tanh" : "exact", H, s.time_samples, p.Omega, p.Y, p.exact.Z,
                     s.Z, e.Z.back(), e.Zseries.back(), p.exact.P_harvest, s.P_harvest, e.P.back(),
                     p.exact.stick_fraction, s.stick_fraction, 1e3 * dt);
    } catch (const HarmonicBalanceError&) {
      e.cpu += cpu_seconds() - t0;
      ++e.failed;
    }
  }
  return e;
}
}  // namespace

int main(int argc, char** argv) {
  std::FILE* csv = argc > 1 ? std::fopen(argv[1], "w") : nullptr;
  if (argc > 1 && !csv) {
    std::fprintf(stderr, "bench_hb_friction: cannot write %s\n", argv[1]);
    return 1;
  }
  if (csv)
    std::fprintf(csv, "friction,H,N,Omega,Y_m,Z_m_exact,Z_m_hb,Z_rel_error,Z_series_rel_error,P_harvest_W_exact,"
                      "P_harvest_W_hb,P_rel_error,stick_fraction_exact,stick_fraction_hb,cpu_ms\n");
  const std::vector<Point> pts = band();
  std::printf("| friction | H | worst Z error | median Z error | worst series Z error | worst P error | median P "
              "error | stick-slip points | failed | CPU ms / point |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  for (HbFriction friction : {HbFriction::dynamic_lagrangian, HbFriction::tanh})
    for (int H : {1, 3, 5, 9, 15, 25}) {
      const Errors e = errors_of(pts, H, friction, 0, csv);
      std::printf("| %s | %d | %.2f%% | %.2f%% | %.2f%% | %.2f%% | %.2f%% | %d | %d | %.2f |\n",
                  friction == HbFriction::tanh ? "tanh (eps 1% of v)" : "exact (dynamic Lagrangian)", H,
                  100 * worst(e.Z), 100 * median(e.Z), 100 * worst(e.Zseries), 100 * worst(e.P), 100 * median(e.P),
                  e.points, e.failed, 1e3 * e.cpu / e.points);
      std::fflush(stdout);
    }
  std::printf("\nExact friction at H = 15, AFT samples N per harmonic:\n\n");
  std::printf("| N / H | N | worst Z error | worst series Z error | worst P error | failed | CPU ms / point |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (int per : {16, 32, 64}) {
    const Errors e = errors_of(pts, 15, HbFriction::dynamic_lagrangian, per, nullptr);
    std::printf("| %d | %d | %.2f%% | %.2f%% | %.2f%% | %d | %.2f |\n", per, per * 15, 100 * worst(e.Z),
                100 * worst(e.Zseries), 100 * worst(e.P), e.failed, 1e3 * e.cpu / e.points);
    std::fflush(stdout);
  }
  if (csv) std::fclose(csv);
  return 0;
}
