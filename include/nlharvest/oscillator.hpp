// Oscillator<Damping, Stiffness, Excitation>: M z'' + f_d + f_k = drive(t, z, z').
// Damping and Stiffness are force laws or Forces<...> sums; the split is for
// readability only (any law may sit in either). Solvers are free functions
// over an oscillator.
#pragma once
#include <cmath>
#include <limits>

#include "excitation.hpp"
#include "forces.hpp"

namespace nlh {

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
  ForceSample forces(double z, double v, FrictionPhase phase, double eps) const {
    ForceSample s;
    for_each_law([&](const auto& law) {
      using L = std::decay_t<decltype(law)>;
      double f, fz, fv;
      if constexpr (is_set_valued_v<L>) {
        if (phase == FrictionPhase::stuck) return;
        if (phase == FrictionPhase::smooth) {
          f = regularised_force(law, z, v, eps);
          fz = regularised_dforce_dz(law, z, v, eps);
          fv = regularised_dforce_dv(law, z, v, eps);
        } else {
          const int d = phase == FrictionPhase::slip_positive ? +1 : -1;
          f = law.slip_force(z, v, d);
          fz = law.dslip_dz(z, v, d);
          fv = law.dslip_dv(z, v, d);
        }
      } else {
        f = law.force(z, v);
        fz = law.dforce_dz(z, v);
        fv = law.dforce_dv(z, v);
      }
      const int r = int(law.power);
      s.total += f; s.dz += fz; s.dv += fv;
      s.role[r] += f; s.role_dz[r] += fz; s.role_dv[r] += fv;
    });
    return s;
  }

  /// Sum of the stick limits of the set-valued laws in a direction (+1 / -1).
  double stick_limit(int direction) const {
    double limit = 0.0;
    for_each_law([&](const auto& law) {
      if constexpr (is_set_valued_v<std::decay_t<decltype(law)>>) limit += law.stick_limit(direction);
    });
    return limit;
  }

  /// Net force on a mass held at rest at z: drive minus the smooth law forces at v = 0.
  double force_at_rest(double t, double z) const {
    return excitation.drive(t, z, 0.0, m) - forces(z, 0.0, FrictionPhase::stuck, 0.0).total;
  }

 private:
  static void check(const std::string& n, double v, Bound b) {
    switch (b) {
      case Bound::any: require_finite(n.c_str(), v); break;
      case Bound::nonnegative: require_nonnegative(n.c_str(), v); break;
      case Bound::positive: require_positive(n.c_str(), v); break;
    }
  }
};

}  // namespace nlh
