// Oscillator<Damping, Stiffness, Excitation>: M z'' + f_d + f_k = drive(t, z, z').
// Damping and Stiffness are force laws or Forces<...> sums; the split is for
// readability only (any law may sit in either). Solvers are free functions
// over an oscillator.
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <type_traits>
#include <utility>

#include "excitation.hpp"
#include "forces.hpp"

namespace nlh {

namespace detail {
/// Laws wrapped with an on/off switch (a bool member `active`).
template <class L, class = void> struct is_switchable : std::false_type {};
template <class L>
struct is_switchable<L, std::void_t<decltype(std::declval<const L&>().active == true)>> : std::true_type {};
}  // namespace detail

/// How set-valued laws (Coulomb, Stribeck) are treated in time integration.
enum class FrictionPhase { smooth, slip_positive, slip_negative, stuck };

struct FrictionTreatment {
  enum Kind { exact, regularised } kind = exact;
  double eps = 1e-4;  // m/s, tanh(v/eps) velocity scale when regularised
  static FrictionTreatment exact_stick_slip() { return {exact, 0.0}; }
  static FrictionTreatment tanh(double eps) {
    require_positive("eps", eps);
    return {regularised, eps};
  }
};

/// Sum of the law forces at (z, v) split by power role, with derivatives.
struct ForceSample {
  double total = 0, dz = 0, dv = 0;
  double role[3] = {0, 0, 0};     // harvested, lost, stored
  double role_dz[3] = {0, 0, 0};
  double role_dv[3] = {0, 0, 0};
};

template <class Damping, class Stiffness, class Excitation = HarmonicBase>
class Oscillator {
 public:
  using damping_type = Damping;
  using stiffness_type = Stiffness;
  using excitation_type = Excitation;
  static constexpr bool has_friction = any_set_valued_v<Damping> || any_set_valued_v<Stiffness>;
  /// Internal states of the laws (friction with memory), damping's first.
  static constexpr int state_count = total_state_count_v<Damping> + total_state_count_v<Stiffness>;

  double m;   // kg, mass the base accelerates
  double M;   // kg, effective (moving) mass
  Damping damping;
  Stiffness stiffness;
  Excitation excitation;

  /// M defaults to m (Section 2); the rig has M > m (eq. 10).
  Oscillator(double mass, Damping d, Stiffness k, Excitation e = Excitation{},
             double effective_mass = std::numeric_limits<double>::quiet_NaN())
      : m(mass), M(std::isnan(effective_mass) ? mass : effective_mass),
        damping(std::move(d)), stiffness(std::move(k)), excitation(std::move(e)) {
    validate();
  }

  void validate() {
    require_positive("mass", m);
    require_positive("effective_mass", M);
    for_each_parameter(damping, [](const std::string& n, double& v, Bound b) { check(n, v, b); });
    for_each_parameter(stiffness, [](const std::string& n, double& v, Bound b) { check(n, v, b); });
    excitation.validate();
  }

  template <class F> void for_each_law(F&& f) { nlh::for_each_law(damping, f); nlh::for_each_law(stiffness, f); }
  template <class F> void for_each_law(F&& f) const { nlh::for_each_law(damping, f); nlh::for_each_law(stiffness, f); }

  /// Law forces at (z, v) for the given friction phase; in `stuck` set-valued
  /// laws contribute nothing here (their reaction is whatever holds the mass).
  /// Only for oscillators without internal states (see forces_with_states).
  ForceSample forces(double z, double v, FrictionPhase phase, double eps) const {
    static_assert(state_count == 0,
                  "this solver evaluates the laws without internal states; a law with memory (Dahl, LuGre, "
                  "Maxwell-slip) needs a solver that carries its states (time integration, steady_state)");
    return forces_with_states(z, v, nullptr, phase, eps);
  }
  /// The same with the laws' internal states `s` (state_count values, concatenated in law order).
  ForceSample forces_with_states(double z, double v, const double* s, FrictionPhase phase, double eps) const {
    return evaluate<true>(z, v, s, phase, eps);
  }
  /// The forces and their power roles only (derivatives left zero): all a
  /// right-hand side needs, and cheaper where a law's derivatives repeat its
  /// force's work (the tanh of regularised friction, polynomials).
  ForceSample force_values(double z, double v, const double* s, FrictionPhase phase, double eps) const {
    return evaluate<false>(z, v, s, phase, eps);
  }

  /// Calls f(law, offset) for every law with internal states; offset indexes its first state.
  template <class F> void for_each_law_with_states(F&& f) const {
    nlh::for_each_law_with_states(damping, f, 0);
    nlh::for_each_law_with_states(stiffness, f, total_state_count_v<Damping>);
  }
  /// The laws' states before any motion.
  void rest_states(double* s) const {
    for_each_law_with_states([&](const auto& law, int offset) { law.rest_state(s + offset); });
  }
  /// Time derivative of the laws' states at (z, v, s).
  void state_derivatives(double z, double v, const double* s, double* ds) const {
    for_each_law_with_states([&](const auto& law, int offset) { law.state_derivative(z, v, s + offset, ds + offset); });
  }
  /// Energy held in the laws' states, by power role (harvested, lost, stored).
  std::array<double, 3> state_energy(const double* s) const {
    std::array<double, 3> e{0.0, 0.0, 0.0};
    for_each_law_with_states([&](const auto& law, int offset) { e[int(law.power)] += law.stored_energy(s + offset); });
    return e;
  }

  /// Sum of the stick limits of the set-valued laws in a direction (+1 / -1).
  double stick_limit(int direction) const {
    double limit = 0.0;
    for_each_law([&](const auto& law) {
      if constexpr (is_set_valued_v<std::decay_t<decltype(law)>>) limit += law.stick_limit(direction);
    });
    return limit;
  }

  /// Net force on a mass held at rest at z: drive minus the smooth law forces at v = 0
  /// (with the laws' internal states s, if any).
  double force_at_rest(double t, double z, const double* s = nullptr) const {
    std::array<double, std::max(state_count, 1)> rest{};
    if (state_count > 0 && s == nullptr) rest_states(rest.data()), s = rest.data();
    return excitation.drive(t, z, 0.0, m) - forces_with_states(z, 0.0, s, FrictionPhase::stuck, 0.0).total;
  }

 private:
  template <bool Derivatives>
  ForceSample evaluate(double z, double v, const double* s, FrictionPhase phase, double eps) const {
    ForceSample out;
    int offset = 0;
    for_each_law([&](const auto& law) {
      using L = std::decay_t<decltype(law)>;
      double f, fz = 0.0, fv = 0.0;
      [[maybe_unused]] const double* ls = nullptr;
      if constexpr (has_states_v<L>) {
        ls = s + offset;
        offset += state_count_v<L>;
      }
      // a switched-off law (identification's and the sweep's Switchable) adds nothing: skip it,
      // since an oscillator may carry many of them and this runs at every AFT sample
      if constexpr (detail::is_switchable<L>::value)
        if (!law.active) return;
      if constexpr (has_states_v<L>) {
        f = law.force(z, v, ls);
        if constexpr (Derivatives) fz = law.dforce_dz(z, v, ls), fv = law.dforce_dv(z, v, ls);
      } else if constexpr (is_set_valued_v<L>) {
        if (phase == FrictionPhase::stuck) return;
        if (phase == FrictionPhase::smooth && eps > 0) {
          if constexpr (Derivatives) {
            const RegularisedSample r = regularised_sample(law, z, v, eps);
            f = r.force, fz = r.dz, fv = r.dv;
          } else {
            f = regularised_force(law, z, v, eps);
          }
        } else {
          // smooth under exact friction: no stick limit to hold the mass, the law slides with v
          const int d = phase == FrictionPhase::slip_positive ? +1
                        : phase == FrictionPhase::slip_negative ? -1
                                                                : (v < 0 ? -1 : +1);
          f = law.slip_force(z, v, d);
          if constexpr (Derivatives) fz = law.dslip_dz(z, v, d), fv = law.dslip_dv(z, v, d);
        }
      } else {
        f = law.force(z, v);
        if constexpr (Derivatives) fz = law.dforce_dz(z, v), fv = law.dforce_dv(z, v);
      }
      const int r = int(law.power);
      out.total += f;
      out.role[r] += f;
      if constexpr (Derivatives) {
        out.dz += fz; out.dv += fv;
        out.role_dz[r] += fz; out.role_dv[r] += fv;
      }
    });
    return out;
  }

  static void check(const std::string& n, double v, Bound b) {
    switch (b) {
      case Bound::any: require_finite(n.c_str(), v); break;
      case Bound::nonnegative: require_nonnegative(n.c_str(), v); break;
      case Bound::positive: require_positive(n.c_str(), v); break;
    }
  }
};

}  // namespace nlh
