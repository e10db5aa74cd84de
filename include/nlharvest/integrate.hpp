// Time integration of an Oscillator (Dormand-Prince 5(4) or CVODE), with exact stick-slip events.
//
// State: z, v and six running integrals, so powers and Fourier coefficients
// are integrated to the same accuracy as the motion instead of by quadrature
// of samples afterwards:
//   E_harvested, E_lost, E_stored = int f_role v dt;  E_in = int drive v dt;
//   I_cos, I_sin = int z cos(w t), z sin(w t) dt   (w = reference frequency).
// Dormand-Prince sums them as quadratures (dopri5.hpp): error-controlled and with dense
// output like the motion, but left out of the stage states, which the right-hand side reads.
// The steppers integrate only the components that can change (TimeIntegrator::Layout): the
// integrals unless IntegrationOptions::integrals is off (simulate() turns it off), and the
// states of the laws that can change them - a switched-off law's states are held (its
// optional states_frozen()). An identified model carries every candidate law with memory,
// mostly switched off: its 15 components shrink to z, v and the live states.
//
// Set-valued laws (Coulomb, Stribeck) are integrated either regularised
// (sgn -> tanh(v/eps), the paper's ode45 approach) or exactly: slip phases with
// a fixed friction direction and a root at v = 0; at a root the mass sticks if
// the net force is within the stick limits, otherwise it reverses; while stuck
// z and v are held and roots watch for breakaway. Every switch restarts the
// integrator (CVodeReInit; a fresh first step for Dormand-Prince), since neither
// the multistep history nor the first-same-as-last stage survives a discontinuity.
//
// Which integrator (IntegrationOptions::stepper): the explicit Dormand-Prince 5(4)
// stepper (dopri5.hpp) or CVODE. The automatic choice is, by this rule:
//  - CVODE BDF from the start when a law with states can change them (pre-sliding
//    friction: its rate |v| / z_ps is stiff at any velocity), or when regularised
//    friction is stiff beyond doubt: lambda = (mean stick limit) / (eps M), the
//    slope of tanh at v = 0, with lambda T_ref > 1.65e4 (Dormand-Prince would need
//    over 5000 stability-limited steps per reference period T_ref = 2 pi / w_ref,
//    or per second without a reference frequency);
//  - otherwise Dormand-Prince, handing over to CVODE BDF at the current state
//    (for the rest of the run and for later runs on the same oscillator) when its
//    stiffness test fires: h |lambda| > 3.25 on 15 accepted steps in a row, i.e.
//    stability and not accuracy sets its step (tanh friction with a small eps
//    while nearly stuck). Exact stick-slip phases, smooth laws and end stops that
//    accuracy must resolve anyway stay explicit.
//  - BDF must then earn the job: it must cover the span Dormand-Prince would have
//    covered in hand_over_trial_steps of its last step in fewer than a
//    1 / hand_over_min_gain share of them (a mean step at least 4x longer; its step
//    costs a Newton solve and a longer state update). Once it has spent that budget
//    short of the span's end it hands back to Dormand-Prince, which then keeps the
//    job, stiffness test or not. The case: a measured drive stepped across its samples
//    at a loose tolerance (a position loop on a record, identification's short fits);
//    the samples' kinks keep BDF's steps shorter than the explicit stability limit.
// integrator_name() / Trajectory::integrator say which ran.
//
// Laws with internal states (friction with memory) add their states after the
// integrals (index LAW_STATES on): integrated with the motion, stiff pre-sliding
// included, on the same Newton path with the analytic Jacobian. The energy
// integrals stay int f v dt; the energy the states hold (state_energy()) is what
// separates a law's dissipation from storage: dissipated = int f v dt - its change.
//
// Variational equations (TimeIntegrator<Osc, true>, oscillators without law states):
// two more column pairs after the integrals (index VARIATIONAL on), d(z, v)(t) times
// the initial perturbation of z and of v, integrated beside the motion with the
// Jacobian of the right-hand side, so one period gives the period map's monodromy.
// At a velocity zero that reverses the slip the saltation matrix scales their
// velocity row by a+ / a- (the accelerations after and before, at v = 0); while
// stuck z and v are held, so the velocity row is zero (entering the stick is the
// saltation with a+ = 0); breakaway needs none (the acceleration is zero on both sides).
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include "cvode.hpp"
#include "dopri5.hpp"
#include "oscillator.hpp"

namespace nlh {

enum StateIndex { Z_ = 0, V_ = 1, E_HARVESTED = 2, E_LOST = 3, E_STORED = 4, E_IN = 5, I_COS = 6, I_SIN = 7 };
constexpr int state_size = 8;
constexpr int LAW_STATES = state_size;  // index of the first law state (laws with memory)
using State = std::array<double, state_size>;

/// CVODE's linear multistep family, when CVODE runs: BDF (stiff problems, the default) or Adams-Moulton
/// (non-stiff, smooth problems at tight tolerances, up to order 12); both use the
/// dense Newton solver with the analytic Jacobian. Oscillators with a live law with
/// states (pre-sliding friction) always use BDF (see TimeIntegrator::has_live_states).
enum class Multistep { bdf, adams };

/// Which integrator: the automatic choice (see the header comment), the explicit
/// Dormand-Prince 5(4) stepper always, or CVODE always (with IntegrationOptions::method).
enum class Stepper { automatic, explicit_rk, cvode };

struct IntegrationOptions {
  FrictionTreatment friction = FrictionTreatment::exact_stick_slip();
  Multistep method = Multistep::bdf;  // CVODE's family when CVODE runs by choice (Stepper::cvode)
  Stepper stepper = Stepper::automatic;
  double rtol = 1e-9;
  double z_scale = 1e-3;     // m, typical displacement: absolute tolerance = rtol * z_scale
  double v_scale = 1e-2;     // m/s
  double e_scale = 1e-3;     // J, typical energy over the run
  double max_step = 0.0;     // s, 0 = CVODE's choice
  // Dormand-Prince ends its steps on a sampled drive's samples (its interpolation kinks
  // there, see dopri5.hpp). Off: steps cross them, losing the method's order at each
  // crossing - cheaper where a looser answer is enough (identification's short fits).
  bool steps_end_on_drive_samples = true;
  // The running integrals (energies, Fourier sums). Off, the steppers leave them out (they stay
  // 0): simulate() turns them off, since a Trajectory carries z and v only.
  bool integrals = true;
  // While stuck the state is constant and CVODE's steps would grow without
  // bound, stepping over a short breakaway window between two root checks; so
  // stuck steps are capped (0 = a hundredth of the reference period, else 10 ms).
  double stuck_max_step = 0.0;  // s
  // simulate(): a step budget growing with the simulated time (0: none), so that a model far
  // faster than the output times fails with IntegrationError instead of crawling
  double max_steps_per_second = 0.0;
  void validate() const {
    require_positive("rtol", rtol);
    require_positive("z_scale", z_scale);
    require_positive("v_scale", v_scale);
    require_positive("e_scale", e_scale);
    require_nonnegative("max_step", max_step);
    require_nonnegative("stuck_max_step", stuck_max_step);
    require_nonnegative("max_steps_per_second", max_steps_per_second);
    if (friction.kind == FrictionTreatment::regularised) require_positive("eps", friction.eps);
  }
};

namespace detail {
template <class L, class = void>
struct has_states_frozen : std::false_type {};
template <class L>
struct has_states_frozen<L, std::void_t<decltype(std::declval<const L&>().states_frozen())>> : std::true_type {};
/// Whether a law with states cannot change them now (a switched-off law says so by an optional
/// `bool states_frozen() const`); the integrators then leave its states out.
template <class L>
bool states_frozen(const L& law) {
  if constexpr (has_states_frozen<L>::value) return law.states_frozen();
  else return (void)law, false;
}
/// cos + i sin of an angle: rotations compose by multiplication.
struct Rotation {
  double c, s;
  Rotation operator*(const Rotation& o) const { return {c * o.c - s * o.s, c * o.s + s * o.c}; }
};
}  // namespace detail

/// Re-usable integrator of one oscillator: reset(), then advance_to() as often as needed.
/// Variational: also integrate the monodromy's columns (see the header comment).
template <class Osc, bool Variational = false>
class TimeIntegrator {
 public:
  static constexpr int law_state_count = Osc::state_count;
  static_assert(!Variational || law_state_count == 0,
                "variational equations are implemented for oscillators without law states");
  /// Index of the first variational state: column 0 (dz, dv) for a perturbed z0, then column 1 for v0.
  static constexpr int VARIATIONAL = state_size + law_state_count;
  static constexpr int size = VARIATIONAL + (Variational ? 4 : 0);
  /// z, v, the integrals, the laws' internal states, then (Variational) the monodromy's columns.
  using State = std::array<double, size>;

  /// Called at every velocity zero (an extremum of z) with (t, z).
  std::function<void(double, double)> on_extremum;

  TimeIntegrator(const Osc& osc, IntegrationOptions options = {})
      : problem_{&osc, FrictionPhase::smooth, options.friction.eps, 0.0, options.steps_end_on_drive_samples,
                 &layout_, options.integrals},
        options_((options.validate(), options)),
        dopri_(problem_, options_.rtol, tolerances(options_).data()) {
    dopri_.set_max_step(options_.max_step);
    choose_stepper(osc);
  }

  /// Point to another oscillator of the same type (sweep re-use, no reallocation).
  void set_oscillator(const Osc& osc) {
    problem_.osc = &osc;
    choose_stepper(osc);
  }
  void set_reference_frequency(double w) {
    problem_.w_ref = w;
    choose_stepper(*problem_.osc);  // the stiffness rule uses the reference period
  }
  void set_stuck_max_step(double h) { options_.stuck_max_step = h; }
  void set_scales(double z_scale, double v_scale, double e_scale) {
    options_.z_scale = z_scale; options_.v_scale = v_scale; options_.e_scale = e_scale;
    options_.validate();
    const auto atol = layout_.compact(tolerances(options_));
    dopri_.set_tolerances(options_.rtol, atol.data());
    if (cvode_) cvode_->set_tolerances(options_.rtol, atol.data());
  }
  /// Watch velocity zeros also in smooth phases (to locate extrema exactly).
  void track_extrema(bool on) { track_extrema_ = on; }

  /// Start from (z0, v0), the laws' states at rest (or `law_states`, law_state_count values).
  void reset(double t0, double z0, double v0, const double* law_states = nullptr) {
    State y{};
    y[Z_] = z0;
    y[V_] = v0;
    if (law_states) std::copy(law_states, law_states + law_state_count, y.begin() + LAW_STATES);
    else problem_.osc->rest_states(y.data() + LAW_STATES);
    restart(t0, y, initial_phase(t0, y));
    stuck_time_ = 0.0;
  }
  /// Continue from a full state (keeps the integrals), e.g. after changing the oscillator.
  void reset(double t0, const State& y) { restart(t0, y, initial_phase(t0, y)); }

  /// Integrate to `t_out`, handling every event on the way; returns the state there.
  const State& advance_to(double t_out) {
    while (t_ < t_out) {
      if (trial_.active) judge_hand_over();   // between steps, events handled
      double t;
      State y{};   // the steppers' components (Layout), scattered into y_
      const bool root = explicit_ ? dopri_.advance(t_out, t, y.data()) : cvode_->advance(t_out, t, y.data());
      if (problem_.phase == FrictionPhase::stuck) stuck_time_ += t - t_;
      t_ = t;
      layout_.scatter(y.data(), y_.data());
      if (root) handle_root();
      else if (explicit_ && dopri_.stiff() && options_.stepper == Stepper::automatic && !keep_explicit_)
        hand_over_to_bdf();
      else if (explicit_ && dopri_.stiff()) dopri_.clear_stiffness();  // explicit by choice: carry on
      else break;
    }
    return y_;
  }

  double time() const { return t_; }
  const State& state() const { return y_; }
  FrictionPhase phase() const { return problem_.phase; }
  double stuck_time() const { return stuck_time_; }
  long rhs_evaluations() const { return dopri_.rhs_evaluations() + (cvode_ ? cvode_->rhs_evaluations() : 0); }
  long steps() const { return dopri_.steps() + (cvode_ ? cvode_->steps() : 0); }
  /// The integrator(s) run since construction or the last set_oscillator(): "dopri5", "cvode-bdf", "cvode-adams",
  /// or "dopri5+cvode-bdf" when the automatic choice handed over on stiffness.
  std::string integrator_name() const {
    std::string name;
    if (used_explicit_) name = "dopri5";
    if (used_cvode_) name += std::string(name.empty() ? "" : "+") + (cvode_adams_ ? "cvode-adams" : "cvode-bdf");
    return name;
  }
  long switches() const { return switches_; }
  /// How often the automatic choice has handed over from Dormand-Prince to CVODE BDF.
  long hand_overs() const { return hand_overs_; }
  /// How often BDF has handed back to Dormand-Prince for not earning the job (see the header comment).
  long hand_backs() const { return hand_backs_; }
  /// How many components the steppers integrate (see Layout).
  int integrated_components() const { return layout_.n; }
  static constexpr double hand_over_trial_steps = 256;   // the trial's span, in Dormand-Prince's steps
  static constexpr double hand_over_min_gain = 4;        // BDF's mean step over Dormand-Prince's, at least
  /// Energy held now in the laws' internal states, by power role (harvested, lost, stored).
  std::array<double, 3> state_energy() const { return problem_.osc->state_energy(y_.data() + LAW_STATES); }

 private:
  /// True when a law with states of `osc` can change them (its state Jacobian at steady
  /// sliding is not zero; a switched-off law's is). Pre-sliding is stiff - its rate is
  /// |v| / z_ps - and Adams is not stable there, so such oscillators are integrated by BDF
  /// whatever IntegrationOptions::method asks (decided at construction).
  static bool has_live_states(const Osc& osc) {
    bool live = false;
    osc.for_each_law_with_states([&](const auto& law, int) {
      constexpr int n = state_count_v<std::decay_t<decltype(law)>>;
      double s[n], d_dz[n], d_dv[n], d_ds[n * n];
      law.sliding_state(0.0, 1.0, s);
      law.state_jacobian(0.0, 1.0, s, d_dz, d_dv, d_ds);
      for (double x : d_ds) live = live || x != 0.0;
    });
    return live;
  }

  /// Applies the rule of the header comment to `osc` (at construction and for every new oscillator).
  void choose_stepper(const Osc& osc) {
    keep_explicit_ = false;
    trial_.active = false;
    const bool resized = choose_layout(osc);
    const bool live = has_live_states(osc), stiff = live || stiff_regularisation(osc);
    explicit_ = options_.stepper == Stepper::explicit_rk || (options_.stepper == Stepper::automatic && !stiff);
    const bool adams = options_.stepper == Stepper::cvode && options_.method == Multistep::adams && !live;
    used_cvode_ = false;
    if (resized) cvode_.reset();   // sized for the old layout
    if (!explicit_ && (!cvode_ || adams != cvode_adams_)) make_cvode(adams);
    used_explicit_ = explicit_;
    used_cvode_ = !explicit_;
  }
  /// Which components the steppers integrate: z, v, the integrals unless switched off, the
  /// states of the laws that can change them, the variational columns (see Layout). Returns
  /// whether the count changed (Dormand-Prince is set to it here; CVODE is sized at creation).
  bool choose_layout(const Osc& osc) {
    Layout l;
    l.n = 0;
    auto take = [&l](int i) { l.full[std::size_t(l.n++)] = i; };
    take(Z_);
    take(V_);
    l.quad_begin = l.n;
    if (options_.integrals)
      for (int i = E_HARVESTED; i < LAW_STATES; ++i) take(i);
    l.quad_end = l.n;
    osc.for_each_law_with_states([&](const auto& law, int offset) {
      if (detail::states_frozen(law)) return;
      for (int i = 0; i < state_count_v<std::decay_t<decltype(law)>>; ++i) take(LAW_STATES + offset + i);
    });
    for (int i = VARIATIONAL; i < size; ++i) take(i);
    const bool resized = l.n != layout_.n;
    layout_ = l;
    const auto atol = layout_.compact(tolerances(options_));
    dopri_.set_dimension(l.n, l.quad_begin, l.quad_end);
    dopri_.set_tolerances(options_.rtol, atol.data());
    if (cvode_ && !resized) cvode_->set_tolerances(options_.rtol, atol.data());
    return resized;
  }
  bool stiff_regularisation(const Osc& osc) const {
    if (!Osc::has_friction || options_.friction.kind != FrictionTreatment::regularised) return false;
    const double lambda = 0.5 * (osc.stick_limit(+1) + osc.stick_limit(-1)) / (options_.friction.eps * osc.M);
    const double T_ref = problem_.w_ref > 0 ? 2 * pi / problem_.w_ref : 1.0;
    return lambda * T_ref > 1.65e4;
  }
  void make_cvode(bool adams) {
    cvode_.reset();
    cvode_ = std::make_unique<Cvode<Problem>>(problem_, layout_.n, options_.rtol,
                                              layout_.compact(tolerances(options_)).data(), adams ? CV_ADAMS : CV_BDF);
    cvode_adams_ = adams;
    if (options_.max_step > 0) cvode_->set_max_step(options_.max_step);
    used_cvode_ = true;
  }
  /// Dormand-Prince found the problem stiff: continue from its last exact state with CVODE BDF.
  void hand_over_to_bdf() {
    explicit_ = false;
    ++hand_overs_;
    if (!cvode_ || cvode_adams_) make_cvode(false);
    trial_ = {true, t_ + hand_over_trial_steps * dopri_.last_step(), cvode_->steps()};
    restart(t_, y_, problem_.phase);
  }
  /// BDF keeps the job when it reaches the trial span's end within its step budget, and hands
  /// back as soon as it has spent the budget short of there.
  void judge_hand_over() {
    if (explicit_) return void(trial_.active = false);
    const double bdf_steps = double(cvode_->steps() - trial_.steps_at_start);
    const bool over_budget = bdf_steps * hand_over_min_gain >= hand_over_trial_steps;
    if (!over_budget && t_ < trial_.t_end) return;   // still on trial
    trial_.active = false;
    if (!over_budget) return;
    explicit_ = true;
    keep_explicit_ = true;
    ++hand_backs_;
    restart(t_, y_, problem_.phase);
  }

  /// The components the steppers integrate: compact component i is full[i] of the State, for
  /// i < n. The others (integrals switched off, the states of a law that cannot change them)
  /// keep their values from the last restart: y_ and Problem::full hold them. Dropping them makes
  /// each step's state update, error norm and CVODE's vector and matrix work as long as the live
  /// components only.
  struct Layout {
    std::array<int, size> full{};
    int n = size;
    int quad_begin = E_HARVESTED, quad_end = LAW_STATES;   // the quadratures, in compact indices
    bool complete() const { return n == size; }
    /// Writes compact values yc into their places of the full state y (the others untouched).
    void scatter(const double* yc, double* y) const {
      if (complete()) return void(std::copy(yc, yc + size, y));
      for (int i = 0; i < n; ++i) y[full[std::size_t(i)]] = yc[i];
    }
    void gather(const double* y, double* yc) const {
      for (int i = 0; i < n; ++i) yc[i] = y[full[std::size_t(i)]];
    }
    State compact(const State& y) const {
      State yc{};
      gather(y.data(), yc.data());
      return yc;
    }
  };

  struct Problem {
    const Osc* osc;
    FrictionPhase phase;
    double eps;
    double w_ref;
    bool breakpoints = true;   // IntegrationOptions::steps_end_on_drive_samples
    const Layout* layout = nullptr;
    bool integrals = true;     // IntegrationOptions::integrals
    // The full state the right-hand side reads: the held components as at the last restart
    // (set there), the live ones scattered in by each call.
    mutable State full{};

    // The steppers' view: compact states (Layout), scattered into `full` for the right-hand side.
    void rhs(double t, const double* yc, double* ydc) const {
      if (layout->complete()) return rhs_full(t, yc, ydc);
      State yd;
      layout->scatter(yc, full.data());
      rhs_full(t, full.data(), yd.data());
      layout->gather(yd.data(), ydc);
    }
    void roots(double t, const double* yc, double* g) const {
      if (layout->complete()) return roots_full(t, yc, g);
      layout->scatter(yc, full.data());
      roots_full(t, full.data(), g);
    }
    void jacobian(double t, const double* yc, double* Jc) const {
      if (layout->complete()) return jacobian_full(t, yc, Jc);
      layout->scatter(yc, full.data());
      std::array<double, size * size> J;
      jacobian_full(t, full.data(), J.data());
      const int n = layout->n;
      for (int c = 0; c < n; ++c)
        for (int r = 0; r < n; ++r) Jc[r + c * n] = J[std::size_t(layout->full[std::size_t(r)] + layout->full[std::size_t(c)] * size)];
    }

    // cos, sin(w_ref t) at the stage times of the Dormand-Prince step under way (begin_step), and
    // at the last time computed directly (CVODE, Dormand-Prince's first step): Newton repeats times.
    mutable std::array<double, 5> stage_t{}, stage_c{}, stage_s{};
    mutable double stage_w = -1.0;
    mutable double trig_t = HUGE_VAL, trig_w = 0.0, trig_c = 1.0, trig_s = 0.0;

    /// The step's stage times are t + (k / 90) h (k = 18, 27, 72, 80, 90): their cosines and sines
    /// rotate the start's by powers of exp(i w h / 90), two trigonometric calls a step instead of
    /// five. The powers' rounding grows with the exponent (to some 90 ulp), the order of the rounding
    /// of w t itself once t spans a few periods, and it is far below any tolerance the stepper accepts.
    void begin_step(double t, double h) const {
      if (!integrals) return;   // the sines feed the Fourier sums only
      static_assert(Explicit::stage_nodes[0] == 18 / 90.0 && Explicit::stage_nodes[1] == 27 / 90.0 &&
                        Explicit::stage_nodes[2] == 72 / 90.0 && Explicit::stage_nodes[3] == 80 / 90.0 &&
                        Explicit::stage_nodes[4] == 1.0,
                    "the rotations below are the stage nodes' multiples of 1/90");
      const double phase = w_ref * t, theta = w_ref * h / 90.0;
      const detail::Rotation start{std::cos(phase), std::sin(phase)}, r1{std::cos(theta), std::sin(theta)};
      const detail::Rotation r2 = r1 * r1, r8 = r2 * r2 * r2 * r2, r9 = r8 * r1, r18 = r9 * r9, r27 = r18 * r9;
      const detail::Rotation r72 = r27 * r27 * r18, r80 = r72 * r8, r90 = r72 * r18;
      const detail::Rotation by[5] = {r18, r27, r72, r80, r90};
      for (int i = 0; i < 5; ++i) {
        const detail::Rotation at = start * by[i];
        stage_t[std::size_t(i)] = t + Explicit::stage_nodes[std::size_t(i)] * h;
        stage_c[std::size_t(i)] = at.c;
        stage_s[std::size_t(i)] = at.s;
      }
      stage_w = w_ref;
    }
    /// cos, sin(w_ref t): from the step's table, else computed (and kept for a repeated t).
    void trig_at(double t, double& c, double& s) const {
      if (w_ref == stage_w)
        for (std::size_t i = 0; i < stage_t.size(); ++i)
          if (t == stage_t[i]) {
            c = stage_c[i], s = stage_s[i];
            return;
          }
      if (t != trig_t || w_ref != trig_w)
        trig_t = t, trig_w = w_ref, trig_c = std::cos(w_ref * t), trig_s = std::sin(w_ref * t);
      c = trig_c, s = trig_s;
    }

    void rhs_full(double t, const double* y, double* yd) const {
      const double z = y[Z_], v = y[V_];
      double c = 1.0, s = 0.0;
      if (integrals) trig_at(t, c, s);
      const double* ls = y + LAW_STATES;
      if (phase == FrictionPhase::stuck) {
        for (int i = 0; i < size; ++i) yd[i] = 0.0;
        osc->state_derivatives(z, 0.0, ls, yd + LAW_STATES);  // held mass: states may still relax
      } else {
        // the variational rows need the force derivatives; the motion alone needs the values only
        const ForceSample f = Variational ? osc->forces_with_states(z, v, ls, phase, eps)
                                          : osc->force_values(z, v, ls, phase, eps);
        osc->state_derivatives(z, v, ls, yd + LAW_STATES);
        const double drive = drive_at(t, s, z, v);
        yd[Z_] = v;
        yd[V_] = (drive - f.total) / osc->M;
        yd[E_HARVESTED] = f.role[0] * v;
        yd[E_LOST] = f.role[1] * v;
        yd[E_STORED] = f.role[2] * v;
        yd[E_IN] = drive * v;
        if constexpr (Variational) variational_rhs(t, y, f, yd);
      }
      if (!integrals) return;
      yd[I_COS] = z * c;
      yd[I_SIN] = z * s;
    }
    /// A harmonic base drive at the reference frequency (a steady state's) re-uses the
    /// sine the Fourier sums need: one trigonometric call per evaluation, not two.
    double drive_at(double t, double s, double z, double v) const {
      if constexpr (std::is_same_v<typename Osc::excitation_type, HarmonicBase>) {
        const HarmonicBase& e = osc->excitation;
        if (integrals && e.w == w_ref && e.phi == 0.0) return -osc->m * e.acceleration_at_sine(s);
      }
      return osc->excitation.drive(t, z, v, osc->m);
    }
    /// The acceleration's derivatives d a / d z, d a / d v (the Jacobian's velocity row).
    std::array<double, 2> acceleration_gradient(double t, double z, double v, const ForceSample& f) const {
      return {(osc->excitation.ddrive_dz(t, z, v, osc->m) - f.dz) / osc->M,
              (osc->excitation.ddrive_dv(t, z, v, osc->m) - f.dv) / osc->M};
    }
    /// Each monodromy column (dz, dv) moves by the Jacobian: dz' = dv, dv' = a_z dz + a_v dv.
    void variational_rhs(double t, const double* y, const ForceSample& f, double* yd) const {
      const std::array<double, 2> a = acceleration_gradient(t, y[Z_], y[V_], f);
      for (int j = VARIATIONAL; j < size; j += 2) {
        yd[j] = y[j + 1];
        yd[j + 1] = a[0] * y[j] + a[1] * y[j + 1];
      }
    }
    /// The acceleration at rest (v = 0) at (t, z) in a slip phase (zero in the stuck one).
    double acceleration_at_rest(double t, double z, const double* ls, FrictionPhase slip) const {
      if (slip == FrictionPhase::stuck) return 0.0;
      const ForceSample f = osc->force_values(z, 0.0, ls, slip, eps);
      return (osc->excitation.drive(t, z, 0.0, osc->m) - f.total) / osc->M;
    }
    /// The drive's kinks (the samples of a sampled drive): Dormand-Prince steps end on them.
    double next_breakpoint(double t) const {
      if constexpr (detail::has_breakpoints<decltype(osc->excitation)>::value)
        return breakpoints ? osc->excitation.next_breakpoint(t) : HUGE_VAL;
      else return (void)t, HUGE_VAL;
    }
    void jacobian_full(double t, const double* y, double* J) const {
      for (int i = 0; i < size * size; ++i) J[i] = 0.0;
      auto at = [J](int row, int col) -> double& { return J[row + col * size]; };
      const double z = y[Z_], v = y[V_];
      at(I_COS, Z_) = std::cos(w_ref * t);
      at(I_SIN, Z_) = std::sin(w_ref * t);
      if constexpr (law_state_count > 0) law_state_jacobian(y, at);
      if (phase == FrictionPhase::stuck) return;
      const ForceSample f = osc->forces_with_states(z, v, y + LAW_STATES, phase, eps);
      const double drive = osc->excitation.drive(t, z, v, osc->m);
      const double dd_z = osc->excitation.ddrive_dz(t, z, v, osc->m);
      const double dd_v = osc->excitation.ddrive_dv(t, z, v, osc->m);
      const std::array<double, 2> a = acceleration_gradient(t, z, v, f);
      at(Z_, V_) = 1.0;
      at(V_, Z_) = a[0];
      at(V_, V_) = a[1];
      // Newton's iteration matrix only: the variational rows' dependence on z and v (through
      // the second derivatives of the forces) is left out, which a modified Newton iteration allows.
      for (int j = VARIATIONAL; j < size; j += 2) {
        at(j, j + 1) = 1.0;
        at(j + 1, j) = a[0];
        at(j + 1, j + 1) = a[1];
      }
      for (int r = 0; r < 3; ++r) {
        at(E_HARVESTED + r, Z_) = v * f.role_dz[r];
        at(E_HARVESTED + r, V_) = f.role[r] + v * f.role_dv[r];
      }
      at(E_IN, Z_) = v * dd_z;
      at(E_IN, V_) = drive + v * dd_v;
    }
    /// The law-state rows (d states'/d z, v, states) and the state columns of the
    /// v and energy rows (the states act through the law forces).
    template <class At>
    void law_state_jacobian(const double* y, At& at) const {
      const bool stuck = phase == FrictionPhase::stuck;
      const double z = y[Z_], v = stuck ? 0.0 : y[V_];
      osc->for_each_law_with_states([&](const auto& law, int offset) {
        constexpr int n = state_count_v<std::decay_t<decltype(law)>>;
        const double* s = y + LAW_STATES + offset;
        double d_dz[n], d_dv[n], d_ds[n * n], df[n];
        law.state_jacobian(z, v, s, d_dz, d_dv, d_ds);
        const int row0 = LAW_STATES + offset;
        for (int i = 0; i < n; ++i) {
          for (int j = 0; j < n; ++j) at(row0 + i, row0 + j) = d_ds[i * n + j];
          if (stuck) continue;  // z and v are held: their columns do not move
          at(row0 + i, Z_) = d_dz[i];
          at(row0 + i, V_) = d_dv[i];
        }
        if (stuck) return;
        law.dforce_ds(z, v, s, df);
        for (int j = 0; j < n; ++j) {
          at(V_, row0 + j) = -df[j] / osc->M;
          at(E_HARVESTED + int(law.power), row0 + j) = v * df[j];
        }
      });
    }
    void roots_full(double t, const double* y, double* g) const {
      if (phase == FrictionPhase::stuck) {
        const double net = osc->force_at_rest(t, y[Z_], y + LAW_STATES);
        g[0] = net - osc->stick_limit(+1);
        g[1] = net + osc->stick_limit(-1);
      } else {
        g[0] = y[V_];
      }
    }
  };

  static std::array<double, size> tolerances(const IntegrationOptions& o) {
    std::array<double, size> a;
    a[Z_] = o.rtol * o.z_scale;
    a[V_] = o.rtol * o.v_scale;
    for (int i = E_HARVESTED; i <= E_IN; ++i) a[i] = o.rtol * o.e_scale;
    a[I_COS] = a[I_SIN] = o.rtol * o.z_scale * 1e-2;
    for (int i = LAW_STATES; i < VARIATIONAL; ++i) a[i] = o.rtol * o.z_scale;  // states are displacement-like
    // the columns start as perturbations of z and v in their own units (see SteadyStateSolver)
    for (int i = VARIATIONAL; i < size; i += 2) a[i] = a[Z_], a[i + 1] = a[V_];
    return a;
  }

  FrictionPhase initial_phase(double t, const State& y) const {
    if (!Osc::has_friction) return FrictionPhase::smooth;
    if (options_.friction.kind == FrictionTreatment::regularised) return FrictionPhase::smooth;
    if (y[V_] > 0) return FrictionPhase::slip_positive;
    if (y[V_] < 0) return FrictionPhase::slip_negative;
    return phase_at_rest(t, y);
  }
  FrictionPhase phase_at_rest(double t, const State& y) const {
    // No friction to hold the mass (every limit 0, as in a model whose friction laws are off):
    // it is free. Held instead, at rest under no force before a drive starts, no root could see
    // the force leave a stick band of zero width.
    if (problem_.osc->stick_limit(+1) <= 0 && problem_.osc->stick_limit(-1) <= 0) return FrictionPhase::smooth;
    const double net = problem_.osc->force_at_rest(t, y[Z_], y.data() + LAW_STATES);
    if (net > problem_.osc->stick_limit(+1)) return FrictionPhase::slip_positive;
    if (net < -problem_.osc->stick_limit(-1)) return FrictionPhase::slip_negative;
    return FrictionPhase::stuck;
  }

  void restart(double t0, const State& y, FrictionPhase phase) {
    problem_.phase = phase;
    t_ = t0;
    y_ = y;
    if (phase == FrictionPhase::stuck) {
      y_[V_] = 0.0;
      for (int j = VARIATIONAL + 1; j < size; j += 2) y_[j] = 0.0;  // held: no velocity perturbation survives
    }
    problem_.full = y_;
    const State yc = layout_.compact(y_);
    if (explicit_) dopri_.reinit(t0, yc.data());
    else cvode_->reinit(t0, yc.data());
    if (phase == FrictionPhase::stuck) {
      double h = options_.stuck_max_step;
      if (h <= 0) h = problem_.w_ref > 0 ? 2 * pi / problem_.w_ref / 100 : 1e-2;
      if (options_.max_step > 0) h = std::min(h, options_.max_step);
      set_max_step(h);
    } else {
      set_max_step(options_.max_step);  // 0 restores the unbounded default
    }
    int directions[2] = {0, 0};
    switch (phase) {
      case FrictionPhase::smooth:
        set_roots(track_extrema_ ? 1 : 0, directions);
        break;
      case FrictionPhase::slip_positive:
        directions[0] = -1;  // v falls through 0
        set_roots(1, directions);
        break;
      case FrictionPhase::slip_negative:
        directions[0] = +1;
        set_roots(1, directions);
        break;
      case FrictionPhase::stuck:
        directions[0] = +1;   // net force rises above the forward limit
        directions[1] = -1;   // or falls below the backward one
        set_roots(2, directions);
        break;
    }
  }

  void set_max_step(double h) {
    if (explicit_) dopri_.set_max_step(h);
    else cvode_->set_max_step(h);
  }
  void set_roots(int count, const int* directions) {
    if (explicit_) dopri_.set_roots(count, directions);
    else cvode_->set_roots(count, directions);
  }

  void handle_root() {
    const FrictionPhase old = problem_.phase;
    if (old == FrictionPhase::smooth) {  // an extremum; nothing switches
      if (on_extremum) on_extremum(t_, y_[Z_]);
      return;
    }
    ++switches_;
    if (old == FrictionPhase::stuck) {
      int info[2] = {0, 0};
      if (explicit_) dopri_.root_info(info);
      else cvode_->root_info(info);
      const FrictionPhase next = info[0] != 0 ? FrictionPhase::slip_positive : FrictionPhase::slip_negative;
      restart(t_, y_, next);
      return;
    }
    if (on_extremum) on_extremum(t_, y_[Z_]);
    y_[V_] = 0.0;
    FrictionPhase next = phase_at_rest(t_, y_);
    if (next == old) next = FrictionPhase::stuck;  // grazing the limit in the old direction
    if constexpr (Variational) reverse_saltation(old, next);
    restart(t_, y_, next);
  }

  /// Saltation at a velocity zero that reverses the slip (event v = 0, no explicit time
  /// dependence): S = I + (f+ - f-) e_v^T / a- scales the velocity row by a+ / a-.
  /// Sticking is restart()'s zero row; a grazing zero (a- = 0) leaves the rows as they are.
  void reverse_saltation(FrictionPhase before, FrictionPhase after) {
    if (after == FrictionPhase::stuck) return;
    const double* ls = y_.data() + LAW_STATES;
    const double a_before = problem_.acceleration_at_rest(t_, y_[Z_], ls, before);
    if (a_before == 0.0) return;
    const double ratio = problem_.acceleration_at_rest(t_, y_[Z_], ls, after) / a_before;
    for (int j = VARIATIONAL + 1; j < size; j += 2) y_[j] *= ratio;
  }

  // The energies and Fourier sums are quadratures of the motion: the stages need not build them.
  using Explicit = Dopri5<Problem, size, E_HARVESTED, LAW_STATES>;

  Layout layout_;
  Problem problem_;
  IntegrationOptions options_;
  Explicit dopri_;
  std::unique_ptr<Cvode<Problem>> cvode_;  // made when CVODE is chosen or the explicit stepper finds stiffness
  bool explicit_ = true;                 // which of the two is integrating now
  bool cvode_adams_ = false;
  bool used_explicit_ = false, used_cvode_ = false;
  double t_ = 0.0;
  State y_{};
  double stuck_time_ = 0.0;
  long switches_ = 0;
  long hand_overs_ = 0, hand_backs_ = 0;
  bool keep_explicit_ = false;   // BDF handed back: the stiffness test no longer hands over
  // A hand-over on trial until t_end: judged between steps by the BDF steps taken since steps_at_start.
  struct HandOverTrial {
    bool active = false;
    double t_end = 0.0;
    long steps_at_start = 0;
  } trial_;
  bool track_extrema_ = false;
};

/// A simulated response sampled at given times.
struct Trajectory {
  std::vector<double> t, z, v;
  long rhs_evaluations = 0;
  std::string integrator;  // which ran (TimeIntegrator::integrator_name())
};

/// Simulates `osc` from (z0, v0) at times[0] and samples z, v at every time (Odeint's integrate_times).
template <class Osc>
Trajectory simulate(const Osc& osc, const std::vector<double>& times, double z0, double v0,
                    IntegrationOptions options = {}) {
  Trajectory out;
  if (times.empty()) return out;
  if (options.stuck_max_step <= 0 && times.size() > 1)
    options.stuck_max_step = (times.back() - times.front()) / double(times.size() - 1);
  options.integrals = false;   // a Trajectory carries z and v only
  TimeIntegrator<Osc> integrator(osc, options);
  integrator.reset(times.front(), z0, v0);
  out.t = times;
  out.z.reserve(times.size());
  out.v.reserve(times.size());
  for (double t : times) {
    const auto& y = integrator.advance_to(t);
    if (!std::isfinite(y[Z_]) || !std::isfinite(y[V_]))
      throw IntegrationError(0, t, "simulation diverged (non-finite state) at t = " + std::to_string(t) + " s");
    if (options.max_steps_per_second > 0 &&
        double(integrator.steps()) > 10000 + options.max_steps_per_second * (t - times.front()))
      throw IntegrationError(CV_TOO_MUCH_WORK, t, "more than " + std::to_string(long(options.max_steps_per_second)) +
                                                      " steps per simulated second by t = " + std::to_string(t) +
                                                      " s: the model moves far faster than the output times");
    out.z.push_back(y[Z_]);
    out.v.push_back(y[V_]);
  }
  out.rhs_evaluations = integrator.rhs_evaluations();
  out.integrator = integrator.integrator_name();
  return out;
}

}  // namespace nlh
