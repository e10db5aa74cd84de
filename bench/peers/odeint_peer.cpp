// Boost.Odeint peer of the Figure-2 sweep: runge_kutta_dopri5 with dense output, sgn -> tanh(v/eps).
//
// Independent of nlharvest (Boost and the standard library only). It reads the workload from
// cases.csv (written by `bench_sweep cases`: model coefficients, the first-harmonic start and the
// amplitude scale of every point) and applies the same steady-state rule as nlh::SteadyStateSolver
// (include/nlharvest/steady_state.hpp; keep the two in step): settled when the state at the period
// boundary repeats to max(settle_tol, 20 rtol) x amplitude; after `shooting_after` plain periods a
// Newton step on the period map (monodromy by two perturbed periods), again after every further
// period, until two shots fail to halve the residual or 20 shots. Extrema are located at the
// velocity zeros on the dense output (as solve_ivp's events do) and the powers are integrated as
// two extra states, so Z and P are computed the same way as nlharvest's.
//
//   odeint_peer --cases cases.csv --eps 1e-3 --rtols 1e-6,1e-8 --settle-factor 10 [--stride 1] --out rows.csv
#include <time.h>

#include <array>
#include <boost/numeric/odeint.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace odeint = boost::numeric::odeint;
using State = std::array<double, 4>;  // z / zs, v / vs, E_harvested / es, E_lost / es

struct Case {
  std::string model;
  int point = 0;
  double Omega = 0, w = 0, Y = 0, m = 0, k = 0, c1 = 0, c3 = 0, fs = 0, z0 = 0, v0 = 0, scale = 0;
  bool c1_harvested = true;
};

std::vector<Case> read_cases(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::string line;
  std::getline(in, line);
  std::vector<Case> cases;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::stringstream ss(line);
    std::vector<std::string> f;
    for (std::string s; std::getline(ss, s, ',');) f.push_back(s);
    if (f.size() != 14) throw std::runtime_error(path + ": expected 14 columns in '" + line + "'");
    Case c;
    c.model = f[0];
    c.point = std::stoi(f[1]);
    c.Omega = std::stod(f[2]);
    c.w = std::stod(f[3]);
    c.Y = std::stod(f[4]);
    c.m = std::stod(f[5]);
    c.k = std::stod(f[6]);
    c.c1 = std::stod(f[7]);
    c.c1_harvested = f[8] == "1";
    c.c3 = std::stod(f[9]);
    c.fs = std::stod(f[10]);
    c.z0 = std::stod(f[11]);
    c.v0 = std::stod(f[12]);
    c.scale = std::stod(f[13]);
    cases.push_back(c);
  }
  return cases;
}

/// M z'' + c1 z' + c3 z'^3 + fs tanh(z'/eps) + k z = m w^2 Y sin(w t), in scaled variables.
struct Rhs {
  Case c;
  double eps, zs, vs, es;
  long* count;
  void operator()(const State& u, State& du, double t) const {
    ++*count;
    const double z = u[0] * zs, v = u[1] * vs;
    const double f1 = c.c1 * v, f3 = c.c3 * v * v * v, ff = c.fs * std::tanh(v / eps);
    const double fh = (c.c1_harvested ? f1 : 0.0) + f3, fl = (c.c1_harvested ? 0.0 : f1) + ff;
    const double drive = c.m * c.w * c.w * c.Y * std::sin(c.w * t);
    du[0] = v / zs;
    du[1] = (drive - f1 - f3 - ff - c.k * z) / c.m / vs;
    du[2] = fh * v / es;
    du[3] = fl * v / es;
  }
};

using Dense = odeint::result_of::make_dense_output<odeint::runge_kutta_dopri5<State>>::type;

/// A continuous dopri5 run that reports velocity zeros and stops at requested times by interpolation.
class Stream {
 public:
  Stream(Rhs rhs, double rtol) : rhs_(rhs), stepper_(odeint::make_dense_output(rtol, rtol, odeint::runge_kutta_dopri5<State>())) {}
  std::function<void(double)> on_extremum;  // z at a velocity zero
  void reset(double t0, const State& u0, double dt0) {
    stepper_.initialize(u0, t0, dt0);
    t_done_ = t0;
    u_done_ = u0;
  }
  State advance_to(double t_end) {
    for (;;) {
      const double tb = stepper_.current_time();
      if (tb >= t_end) {
        State ue;
        stepper_.calc_state(t_end, ue);
        events(t_done_, u_done_, t_end, ue);
        t_done_ = t_end;
        u_done_ = ue;
        return ue;
      }
      events(t_done_, u_done_, tb, stepper_.current_state());
      t_done_ = tb;
      u_done_ = stepper_.current_state();
      stepper_.do_step(std::ref(rhs_));
      if (!std::isfinite(stepper_.current_state()[0])) throw std::runtime_error("dopri5 diverged");
    }
  }
  double last_step() const { return stepper_.current_time_step(); }

 private:
  void events(double ta, const State& ua, double tb, const State& ub) {
    if (!(ua[1] * ub[1] < 0.0) || !on_extremum) return;
    // Illinois regula falsi on the dense output's velocity (z is flat there, so any t error is second order).
    double a = ta, b = tb, fa = ua[1], fb = ub[1];
    State u = ub;
    int side = 0;
    for (int it = 0; it < 100; ++it) {
      const double c = (a * fb - b * fa) / (fb - fa);
      stepper_.calc_state(c, u);
      const double fc = u[1];
      if (fc * fb > 0) {
        b = c, fb = fc;
        if (side == -1) fa *= 0.5;
        side = -1;
      } else if (fc * fa > 0) {
        a = c, fa = fc;
        if (side == +1) fb *= 0.5;
        side = +1;
      } else {
        break;  // exactly zero
      }
      if (b - a <= 1e-13 * (1.0 + std::abs(b)) || std::abs(fc) <= 1e-15) break;
    }
    on_extremum(u[0]);
  }
  Rhs rhs_;
  Dense stepper_;
  double t_done_ = 0;
  State u_done_{};
};

struct Result {
  double Z = NAN, P_harvest = NAN, P_loss = NAN;
  int periods = 0;
  bool settled = false;
};

Result steady_state(const Case& c, double eps, double rtol, double settle_tol, int shooting_after, int max_periods,
                    long* count) {
  const double zs = c.scale, vs = c.scale * c.w, es = c.m * c.w * c.w * c.Y * c.scale;
  Stream s(Rhs{c, eps, zs, vs, es, count}, rtol);
  double zmin = 0, zmax = 0;
  s.on_extremum = [&](double u0) { zmin = std::min(zmin, u0 * zs); zmax = std::max(zmax, u0 * zs); };
  const double T = 2 * M_PI / c.w;
  double t0 = 0;
  State u{c.z0 / zs, c.v0 / vs, 0, 0};
  s.reset(t0, u, T / 100);
  Result r;
  const double tol = std::max(settle_tol, 20.0 * rtol);
  int plain = 0, shots = 0, failed_shots = 0;
  double last_residual = INFINITY;
  for (int n = 0; n < max_periods; ++n) {
    const State start = u;
    zmin = zmax = start[0] * zs;
    const State end = s.advance_to(t0 + T);
    u = end;
    zmin = std::min(zmin, end[0] * zs);
    zmax = std::max(zmax, end[0] * zs);
    ++r.periods;
    ++plain;
    const double Z = 0.5 * (zmax - zmin), ref = std::max(Z, c.scale * 1e-6);
    const double F[2] = {(end[0] - start[0]) * zs, (end[1] - start[1]) * vs};
    const double residual = std::max(std::abs(F[0]) / ref, std::abs(F[1]) / (ref * c.w));
    const double t_start = t0;
    t0 += T;
    if (residual <= tol) {
      r.Z = Z < 1e-14 ? 0.0 : Z;
      r.P_harvest = (end[2] - start[2]) * es / T;
      r.P_loss = (end[3] - start[3]) * es / T;
      r.settled = true;
      return r;
    }
    if (shots > 0 && residual > 0.5 * last_residual) ++failed_shots;
    last_residual = residual;
    if (shooting_after > 0 && plain >= shooting_after && failed_shots < 2 && shots < 20) {
      ++shots;
      const double dt = s.last_step();
      const double x[2] = {start[0] * zs, start[1] * vs};
      double J[2][2];
      for (int j = 0; j < 2; ++j) {
        double xp[2] = {x[0], x[1]};
        const double h = 1e-6 * (j == 0 ? ref : ref * c.w);
        xp[j] += h;
        s.reset(t_start, State{xp[0] / zs, xp[1] / vs, 0, 0}, dt);
        const State e = s.advance_to(t_start + T);
        ++r.periods;
        J[0][j] = (e[0] * zs - end[0] * zs) / h - (j == 0);
        J[1][j] = (e[1] * vs - end[1] * vs) / h - (j == 1);
      }
      const double det = J[0][0] * J[1][1] - J[0][1] * J[1][0];
      double zn = end[0] * zs, vn = end[1] * vs;  // fallback: the plain iterate
      if (std::isfinite(det) && std::abs(det) > 1e-14) {
        const double zt = x[0] - (J[1][1] * F[0] - J[0][1] * F[1]) / det;
        const double vt = x[1] - (-J[1][0] * F[0] + J[0][0] * F[1]) / det;
        if (std::isfinite(zt) && std::isfinite(vt) && std::abs(zt - x[0]) < 10 * ref) zn = zt, vn = vt;
      }
      u = State{zn / zs, vn / vs, 0, 0};
      s.reset(t0, u, dt);
      plain = shooting_after - 1;
    }
  }
  return r;
}

double cpu_now() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

int main(int argc, char** argv) {
  std::map<std::string, std::string> a = {{"--cases", ""}, {"--eps", "1e-3"}, {"--rtols", "1e-8"},
                                          {"--settle-factor", "20"}, {"--shooting-after", "1"},
                                          {"--max-periods", "400"}, {"--stride", "1"}, {"--offset", "0"},
                                          {"--method", "odeint_dopri5"}, {"--out", ""}};
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!a.count(argv[i])) {
      std::cerr << "odeint_peer: unknown option " << argv[i] << "\n";
      return 2;
    }
    a[argv[i]] = argv[i + 1];
  }
  if (a["--cases"].empty() || a["--out"].empty()) {
    std::cerr << "odeint_peer: --cases and --out are required\n";
    return 2;
  }
  try {
    const std::vector<Case> cases = read_cases(a["--cases"]);
    std::vector<double> rtols;
    std::stringstream ss(a["--rtols"]);
    for (std::string s; std::getline(ss, s, ',');) rtols.push_back(std::stod(s));
    const double eps = std::stod(a["--eps"]), factor = std::stod(a["--settle-factor"]);
    const int shooting_after = std::stoi(a["--shooting-after"]), max_periods = std::stoi(a["--max-periods"]);
    const int stride = std::stoi(a["--stride"]), offset = std::stoi(a["--offset"]);
    std::FILE* f = std::fopen(a["--out"].c_str(), "w");
    if (!f) throw std::runtime_error(a["--out"] + ": cannot open for writing");
    std::fprintf(f, "method,model,rtol,settle_tol,point,Omega,Z_m,P_harvest_W,P_loss_W,periods,rhs_evaluations,"
                    "seconds,cpu_seconds,settled\n");
    for (double rtol : rtols)
      for (const Case& c : cases) {
        if (c.point % stride != offset) continue;
        long count = 0;
        const auto w0 = std::chrono::steady_clock::now();
        const double c0 = cpu_now();
        Result r;
        try {
          r = steady_state(c, eps, rtol, factor * rtol, shooting_after, max_periods, &count);
        } catch (const std::exception&) {
          r = Result{};
        }
        const double cpu = cpu_now() - c0;
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
        std::fprintf(f, "%s,%s,%.3g,%.3g,%d,%.17g,%.17g,%.17g,%.17g,%d,%ld,%.9g,%.9g,%d\n", a["--method"].c_str(),
                     c.model.c_str(), rtol, factor * rtol, c.point, c.Omega, r.Z, r.P_harvest, r.P_loss, r.periods,
                     count, wall, cpu, int(r.settled));
      }
    std::fclose(f);
  } catch (const std::exception& e) {
    std::cerr << "odeint_peer: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
