// Dormand-Prince 5(4) explicit Runge-Kutta stepper with dense output, root
// location on the dense output and Hairer's stiffness test, with the same
// interface as Cvode<Problem> (reinit, set_roots, advance, root_info, ...), so
// TimeIntegrator drives either. A Problem provides
//   void rhs(double t, const double* y, double* ydot);
//   void roots(double t, const double* y, double* g);      // root_count() values
// The state is a fixed-size array (no allocation, no type erasure: a step of a
// 2-state oscillator with its running integrals costs six rhs calls).
//
// Step control and the initial step follow Hairer, Norsett & Wanner (Solving
// ODEs I, DOPRI5): weighted RMS error with the per-component absolute
// tolerances CVODE gets, PI step-size controller. Dense output is the 4th-order
// continuous extension of the method. Roots are watched at step ends (as CVODE
// does) and located on the dense output by the Illinois method; the returned
// time is the bracket end past the root, so continuing from it cannot see the
// same root again. A root function exactly zero where the watch starts (v = 0 at
// the start of a slip phase) takes its sign just past that point, as CVODE does.
//
// Breakpoints: a Problem may also provide
//   double next_breakpoint(double t) const;   // first time > t where rhs has a kink (HUGE_VAL: none)
// and steps then end on every breakpoint instead of crossing it. A drive interpolated between
// samples has a kink (linear) or a jump in its second derivative (cubic) at every sample; a
// step across one loses the method's order there, and its embedded error estimate, built from
// the same stages, does not see what it lost (linear interpolation: 7x CVODE's error at the
// same tolerance). Stepping from sample to sample keeps each step smooth.
//
// Step hook: a Problem may also provide
//   void begin_step(double t, double h) const;   // the stages come at t + c h, c in stage_nodes
// called before every attempted step, so it can prepare what its right-hand side needs at the
// stage times at once (the drive's sines by rotation: integrate.hpp).
//
// Quadratures: the components [QBegin, QEnd) are running integrals whose derivatives do not
// depend on the state's own integrals (rhs never reads them). They are summed with the method's
// weights and enter the error estimate and the dense output like the other components, but the
// stage states are built for the other components only. set_dimension() narrows the
// integration to the first n components (and the quadratures to a range of them) at run time:
// N is then the capacity.
//
// Stiffness: h |lambda| is estimated every step from the last two stages, which
// are evaluated at the same time (|f(y1) - f(y_6)| / |y1 - y_6|, Hairer's test);
// when it exceeds 3.25 (the edge of the method's stability region) on 15
// accepted steps in a row the step size is set by stability, not accuracy, and
// advance() stops and reports stiff() so the caller can hand over to an implicit
// method.
#pragma once
#include <algorithm>
#include <array>
#include <cfloat>
#include <cmath>
#include <string>
#include <type_traits>
#include <utility>

#include "cvode.hpp"  // IntegrationError

namespace nlh {

namespace detail {
template <class P, class = void>
struct has_breakpoints : std::false_type {};
template <class P>
struct has_breakpoints<P, std::void_t<decltype(std::declval<const P&>().next_breakpoint(0.0))>> : std::true_type {};
template <class P, class = void>
struct has_begin_step : std::false_type {};
template <class P>
struct has_begin_step<P, std::void_t<decltype(std::declval<const P&>().begin_step(0.0, 0.0))>> : std::true_type {};
}  // namespace detail

template <class Problem, int N, int QBegin = N, int QEnd = N>
class Dopri5 {
  static_assert(0 <= QBegin && QBegin <= QEnd && QEnd <= N, "Dopri5: quadratures must be a range of the state");

 public:
  using State = std::array<double, N>;
  static constexpr int max_roots = 2;
  /// The distinct stage times of a step from t of size h: t + c h for these c (c = 1 twice: the last two stages).
  static constexpr std::array<double, 5> stage_nodes = {1. / 5, 3. / 10, 4. / 5, 8. / 9, 1.};

  Dopri5(Problem& problem, double rtol, const double* atol) : problem_(problem) { set_tolerances(rtol, atol); }

  /// Integrate only the first n components (n <= N; the problem reads and writes n values), the
  /// quadratures being [q_begin, q_end) of them; set the tolerances and reinit() after.
  void set_dimension(int n, int q_begin, int q_end) {
    if (!(0 < n && n <= N && 0 <= q_begin && q_begin <= q_end && q_end <= n))
      throw std::logic_error("Dopri5: dimension and quadratures out of range");
    n_ = n, q_begin_ = q_begin, q_end_ = q_end;
  }
  int dimension() const { return n_; }

  void set_tolerances(double rtol, const double* atol) {
    rtol_ = rtol;
    std::copy(atol, atol + n_, atol_.begin());
  }
  /// Largest step (0 = unbounded).
  void set_max_step(double h) { h_max_ = h > 0 ? h : HUGE_VAL; }
  /// Number of root functions and the crossing direction watched for each (0 = both).
  void set_roots(int count, const int* directions) {
    if (count < 0 || count > max_roots) throw std::logic_error("Dopri5: at most 2 root functions");
    nroots_ = count;
    std::copy(directions, directions + count, directions_.begin());
  }
  /// Restart from (t0, y0): the previous step's dense output is discarded.
  void reinit(double t0, const double* y0) {
    std::copy(y0, y0 + n_, y1_.begin());
    t0_ = t1_ = t_cur_ = t0;
    problem_.rhs(t0, y1_.data(), k_[6].data());
    ++nfe_;
    h_ = initial_step();
    log_fac_old_ = log_fac_floor;
    stiff_count_ = non_stiff_count_ = 0;
    stiff_ = false;
  }

  /// Advances towards tout; returns true if it stopped at a root. y receives the
  /// state at the returned time t. Returns false with t < tout when stiff().
  bool advance(double tout, double& t, double* y) {
    long taken = 0;
    while (true) {
      if (t_cur_ < t1_) {  // part of the last step's dense output not scanned yet
        const double t_end = std::min(t1_, tout);
        if (nroots_ > 0 && find_root(t_cur_, t_end)) {
          t = t_cur_;
          dense(t, y);
          return true;
        }
        t_cur_ = t_end;
        if (t_end >= tout) {
          t = tout;
          dense(tout, y);
          return false;
        }
      }
      if (stiff_) {  // stop at the last accepted step's end, where the state is exact
        t = t1_;
        std::copy(y1_.begin(), y1_.begin() + n_, y);
        return false;
      }
      if (++taken > max_steps_per_call)
        throw IntegrationError(CV_TOO_MUCH_WORK, t1_,
                               "explicit Runge-Kutta failed with CV_TOO_MUCH_WORK at t = " + std::to_string(t1_) +
                                   " s: more than " + std::to_string(max_steps_per_call) + " steps without reaching " +
                                   std::to_string(tout) + " s; the response may be very stiff or chattering: try "
                                   "the CVODE BDF integrator, a larger tanh eps, or a looser tolerance");
      step();
    }
  }
  /// Which roots were found at the last root return (+1 / -1 direction, 0 none).
  void root_info(int* info) const { std::copy(root_info_.begin(), root_info_.begin() + nroots_, info); }
  /// True when the stiffness test fired (see the header comment); cleared by reinit().
  bool stiff() const { return stiff_; }
  /// Go on explicitly after stiff() (the caller chose this stepper whatever the cost).
  void clear_stiffness() { stiff_ = false, stiff_count_ = 0; }

  long rhs_evaluations() const { return nfe_; }
  long steps() const { return steps_; }
  /// The last accepted step's size.
  double last_step() const { return h_step_; }

 private:
  // CVODE's budget (CVodeSetMaxNumSteps in cvode.hpp); the failures carry CVODE's flags, so
  // callers handle both integrators alike.
  static constexpr long max_steps_per_call = 200000;
  static inline const double log_fac_floor = std::log(1e-4);  // the controller's memory of a tiny error

  double weight(int i, double a, double b) const { return atol_[i] + rtol_ * std::max(std::abs(a), std::abs(b)); }

  /// Hairer's starting step: from the sizes of y, f and an estimate of f'.
  double initial_step() {
    const State& f0 = k_[6];
    double dnf = 0, dny = 0;
    for (int i = 0; i < n_; ++i) {
      const double sk = weight(i, y1_[i], 0.0);
      dnf += f0[i] * f0[i] / (sk * sk);
      dny += y1_[i] * y1_[i] / (sk * sk);
    }
    double h = (dnf <= 1e-10 || dny <= 1e-10) ? 1e-6 : 0.01 * std::sqrt(dny / dnf);
    h = std::min(h, h_max_);
    State y{}, f1{};
    for (int i = 0; i < n_; ++i) y[i] = y1_[i] + h * f0[i];
    problem_.rhs(t1_ + h, y.data(), f1.data());
    ++nfe_;
    double der2 = 0;
    for (int i = 0; i < n_; ++i) {
      const double sk = weight(i, y1_[i], 0.0), d = (f1[i] - f0[i]) / sk;
      der2 += d * d;
    }
    der2 = std::sqrt(der2 / n_) / h;
    const double der12 = std::max(der2, std::sqrt(dnf / n_));
    const double h1 = der12 <= 1e-15 ? std::max(1e-6, h * 1e-3) : std::pow(0.01 / der12, 0.2);
    return std::min({100 * h, h1, h_max_});
  }

  /// The first breakpoint more than h_min past t (HUGE_VAL when the problem has none).
  double next_breakpoint(double t, double h_min) const {
    if constexpr (detail::has_breakpoints<Problem>::value) {
      double b = problem_.next_breakpoint(t);
      if (b - t <= h_min) b = problem_.next_breakpoint(t + h_min);
      return b;
    } else {
      (void)t, (void)h_min;
      return HUGE_VAL;
    }
  }

  /// y = y0 + h * sum_j a_j k_j over the components the stages read (not the quadratures).
  template <std::size_t S>
  void stage_state(double h, const State& y0, const std::array<double, S>& a,
                   const std::array<const State*, S>& k, State& y) const {
    auto combine = [&](int i) {
      double sum = 0.0;
      for (std::size_t j = 0; j < S; ++j) sum += a[j] * (*k[j])[std::size_t(i)];
      y[std::size_t(i)] = y0[std::size_t(i)] + h * sum;
    };
    for (int i = 0; i < q_begin_; ++i) combine(i);
    for (int i = q_end_; i < n_; ++i) combine(i);
  }

  /// One accepted step from (t1_, y1_); retries with smaller steps until the error test passes.
  void step() {
    static constexpr double c2 = stage_nodes[0], c3 = stage_nodes[1], c4 = stage_nodes[2], c5 = stage_nodes[3];
    static constexpr double a21 = 1. / 5, a31 = 3. / 40, a32 = 9. / 40, a41 = 44. / 45, a42 = -56. / 15,
                            a43 = 32. / 9, a51 = 19372. / 6561, a52 = -25360. / 2187, a53 = 64448. / 6561,
                            a54 = -212. / 729, a61 = 9017. / 3168, a62 = -355. / 33, a63 = 46732. / 5247,
                            a64 = 49. / 176, a65 = -5103. / 18656, a71 = 35. / 384, a73 = 500. / 1113,
                            a74 = 125. / 192, a75 = -2187. / 6784, a76 = 11. / 84;
    static constexpr double e1 = 71. / 57600, e3 = -71. / 16695, e4 = 71. / 1920, e5 = -17253. / 339200,
                            e6 = 22. / 525, e7 = -1. / 40;
    const State y0 = y1_, k1 = k_[6];  // first-same-as-last: f(t1, y1) from the previous step
    const double t = t1_;
    // CVODE's test: the tolerance must exceed the rounding of y. Each term is below
    // DBL_EPSILON / rtol, so it can only fail for rtol < DBL_EPSILON.
    double size = 0;
    if (rtol_ < DBL_EPSILON)
      for (int i = 0; i < n_; ++i) size += std::pow(DBL_EPSILON * y0[i] / weight(i, y0[i], 0.0), 2);
    if (std::sqrt(size / n_) > 1)
      throw IntegrationError(CV_TOO_MUCH_ACC, t,
                             "explicit Runge-Kutta failed with CV_TOO_MUCH_ACC at t = " + std::to_string(t) +
                                 " s: the requested tolerance is below machine precision; loosen it");
    bool rejected = false;
    // The smallest step that still moves t by a few ulps; the error test must pass there.
    const double h_min = 16 * DBL_EPSILON * std::max(1.0, std::abs(t));
    const double t_break = next_breakpoint(t, h_min);
    while (true) {
      double h = std::max(std::min(h_, h_max_), h_min);
      const bool to_break = t + h >= t_break - h_min;   // this step ends on the breakpoint
      if (to_break) h = t_break - t;
      if constexpr (detail::has_begin_step<Problem>::value) problem_.begin_step(t, h);
      State y{}, y6{}, y7{};
      State& k2 = k_[1]; State& k3 = k_[2]; State& k4 = k_[3]; State& k5 = k_[4]; State& k6 = k_[5];
      State& k7 = k_[6];
      stage_state<1>(h, y0, {a21}, {&k1}, y);
      problem_.rhs(t + c2 * h, y.data(), k2.data());
      stage_state<2>(h, y0, {a31, a32}, {&k1, &k2}, y);
      problem_.rhs(t + c3 * h, y.data(), k3.data());
      stage_state<3>(h, y0, {a41, a42, a43}, {&k1, &k2, &k3}, y);
      problem_.rhs(t + c4 * h, y.data(), k4.data());
      stage_state<4>(h, y0, {a51, a52, a53, a54}, {&k1, &k2, &k3, &k4}, y);
      problem_.rhs(t + c5 * h, y.data(), k5.data());
      for (int i = 0; i < n_; ++i)
        y6[i] = y0[i] + h * (a61 * k1[i] + a62 * k2[i] + a63 * k3[i] + a64 * k4[i] + a65 * k5[i]);
      problem_.rhs(t + h, y6.data(), k6.data());
      for (int i = 0; i < n_; ++i)
        y7[i] = y0[i] + h * (a71 * k1[i] + a73 * k3[i] + a74 * k4[i] + a75 * k5[i] + a76 * k6[i]);
      State k7_trial{};
      problem_.rhs(t + h, y7.data(), k7_trial.data());
      nfe_ += 6;
      double err = 0;
      for (int i = 0; i < n_; ++i) {
        const double e = h * (e1 * k1[i] + e3 * k3[i] + e4 * k4[i] + e5 * k5[i] + e6 * k6[i] + e7 * k7_trial[i]);
        const double r = e / weight(i, y0[i], y7[i]);
        err += r * r;
      }
      err = std::sqrt(err / n_);
      // PI controller (Hairer: beta = 0.04, safety 0.9, growth in [1/5, 10]), in logarithms:
      // err^0.17 / err_old^0.04 costs one log and one exp a step instead of two pow calls.
      const double log_err = std::log(err);
      if (err <= 1.0) {
        double fac = std::clamp(std::exp(0.17 * log_err - 0.04 * log_fac_old_) / 0.9, 0.1, 5.0);
        log_fac_old_ = std::max(log_err, log_fac_floor);
        double h_new = h / fac;
        if (rejected) h_new = std::min(h_new, h);
        // a step cut short by a breakpoint says little about a longer one: keep the proposal
        if (to_break && !rejected) h_new = std::max(h_new, std::min(h_, h_max_));
        k7 = k7_trial;
        accept(t, h, y0, k1, y6, y7, to_break ? t_break : t + h);
        h_ = h_new;
        return;
      }
      if (h <= h_min || !std::isfinite(h))
        throw IntegrationError(CV_ERR_FAILURE, t,
                               "explicit Runge-Kutta failed with CV_ERR_FAILURE at t = " + std::to_string(t) +
                                   " s: the step size collapsed (the error test failed at the smallest step, or "
                                   "the model returned a non-finite value); check the parameters for extreme values "
                                   "or loosen the tolerance");
      rejected = true;
      h_ = std::isfinite(err) ? h / std::min(5.0, std::exp(0.17 * log_err) / 0.9) : 0.1 * h;
    }
  }

  /// Stores the accepted step [t, t + h]: the end state, the dense-output coefficients, the stiffness test.
  void accept(double t, double h, const State& y0, const State& k1, const State& y6, const State& y7, double t_end) {
    static constexpr double d1 = -12715105075. / 11282082432, d3 = 87487479700. / 32700410799,
                            d4 = -10690763975. / 1880347072, d5 = 701980252875. / 199316789632,
                            d6 = -1453857185. / 822651844, d7 = 69997945. / 29380423;
    const State &k3 = k_[2], &k4 = k_[3], &k5 = k_[4], &k6 = k_[5], &k7 = k_[6];
    double num = 0, den = 0;
    for (int i = 0; i < n_; ++i) {
      const double dy = y7[i] - y0[i], bspl = h * k1[i] - dy;
      rcont_[0][i] = y0[i];
      rcont_[1][i] = dy;
      rcont_[2][i] = bspl;
      rcont_[3][i] = dy - h * k7[i] - bspl;
      rcont_[4][i] = h * (d1 * k1[i] + d3 * k3[i] + d4 * k4[i] + d5 * k5[i] + d6 * k6[i] + d7 * k7[i]);
      const double w = weight(i, y0[i], y7[i]), df = (k7[i] - k6[i]) / w, dx = (y7[i] - y6[i]) / w;
      num += df * df;
      den += dx * dx;
    }
    if (den > 0 && h * std::sqrt(num / den) > 3.25) non_stiff_count_ = 0, stiff_ = ++stiff_count_ >= 15;
    else if (++non_stiff_count_ >= 6) stiff_count_ = 0;
    y1_ = y7;
    t0_ = t;
    t1_ = t_end;
    h_step_ = h;
    t_cur_ = t;
    ++steps_;
  }

  /// The state at t in the last accepted step (4th-order continuous extension).
  void dense(double t, double* y) const {
    if (t == t1_) {
      std::copy(y1_.begin(), y1_.begin() + n_, y);
      return;
    }
    const double s = (t - t0_) / h_step_, s1 = 1.0 - s;
    for (int i = 0; i < n_; ++i)
      y[i] = rcont_[0][i] + s * (rcont_[1][i] + s1 * (rcont_[2][i] + s * (rcont_[3][i] + s1 * rcont_[4][i])));
  }
  void roots_at(double t, double* g) const {
    State y{};
    dense(t, y.data());
    problem_.roots(t, y.data(), g);
  }
  bool crosses(int i, double ga, double gb) const {
    const int d = directions_[std::size_t(i)];
    const bool down = ga > 0 && gb <= 0, up = ga < 0 && gb >= 0;
    return d < 0 ? down : d > 0 ? up : (down || up);
  }

  /// Earliest watched crossing in (a, b]: sets t_cur_ just past it and root_info_.
  bool find_root(double a, double b) {
    std::array<double, max_roots> ga{}, gb{}, g_after{};
    roots_at(a, ga.data());
    roots_at(b, gb.data());
    // A root function exactly zero at a (v = 0 where a slip phase starts) has no sign to
    // cross from: its sign just past a is the baseline (as CVODE does), else a dip that
    // returns within the step - a slip of a fraction of a step before sticking - is missed.
    const double a_plus = std::min(b, a + std::max(100 * DBL_EPSILON * (std::abs(a) + h_step_), 1e-3 * h_step_));
    bool zero_at_a = false;
    for (int i = 0; i < nroots_; ++i) zero_at_a = zero_at_a || ga[std::size_t(i)] == 0.0;
    if (zero_at_a) roots_at(a_plus, g_after.data());
    double t_root = HUGE_VAL;
    int which = -1, direction = 0;
    for (int i = 0; i < nroots_; ++i) {
      const std::size_t k = std::size_t(i);
      const double from = ga[k] == 0.0 ? a_plus : a, g_from = ga[k] == 0.0 ? g_after[k] : ga[k];
      if (!crosses(i, g_from, gb[k])) continue;
      const double tr = locate(i, from, g_from, b, gb[k]);
      if (tr < t_root) t_root = tr, which = i, direction = g_from < 0 ? +1 : -1;
    }
    if (which < 0) return false;
    root_info_.fill(0);
    root_info_[std::size_t(which)] = direction;
    t_cur_ = t_root;
    return true;
  }
  /// Illinois regula falsi on root function i over [a, b] with a sign change; returns the
  /// end of the final bracket on b's side (CVODE's tolerance: 100 ulp of t and h).
  double locate(int i, double a, double fa, double b, double fb) const {
    const double tol = 100 * DBL_EPSILON * (std::abs(b) + std::abs(h_step_));
    std::array<double, max_roots> g{};
    int side = 0;
    for (int it = 0; it < 200 && b - a > tol; ++it) {
      double c = (a * fb - b * fa) / (fb - fa);
      if (!(c > a && c < b)) c = 0.5 * (a + b);
      c = std::clamp(c, a + 0.5 * tol, b - 0.5 * tol);
      roots_at(c, g.data());
      const double fc = g[std::size_t(i)];
      if (crosses(i, fa, fc)) {  // root in (a, c]
        b = c, fb = fc;
        if (side == -1) fa *= 0.5;
        side = -1;
      } else {
        a = c, fa = fc;
        if (side == +1) fb *= 0.5;
        side = +1;
      }
    }
    return b;
  }

  Problem& problem_;
  int n_ = N, q_begin_ = QBegin, q_end_ = QEnd;   // the components integrated (set_dimension)
  double rtol_ = 1e-9;
  State atol_{};
  double h_max_ = HUGE_VAL;
  double h_ = 0, h_step_ = 1, log_fac_old_ = 0;  // log of the last accepted error (at least 1e-4)
  double t0_ = 0, t1_ = 0, t_cur_ = 0;
  State y1_{};
  std::array<State, 7> k_{};      // stages; k_[6] = f(t1_, y1_)
  std::array<State, 5> rcont_{};  // dense-output coefficients of the last step
  int nroots_ = 0;
  std::array<int, max_roots> directions_{}, root_info_{};
  int stiff_count_ = 0, non_stiff_count_ = 0;
  bool stiff_ = false;
  long nfe_ = 0, steps_ = 0;
};

}  // namespace nlh
