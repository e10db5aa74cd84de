// The identified model: one compile-time type holding every law identification
// may use (the starting laws and all candidates), each behind an on/off switch.
// The candidate list is a template parameter pack, so a new force law joins
// identification by naming its type (DefaultModel<MyLaw>) - no identification
// code switches on law types; everything goes through for_each_law and the
// force-law concept.
#pragma once
#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cmath>
#include <iterator>
#include <limits>
#include <map>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "../forces.hpp"
#include "../forces/all.hpp"
#include "record.hpp"

namespace nlh {

namespace detail {
/// Forwards the optional `replaces` list of a law (the laws it generalises).
template <class L, class = void> struct ReplacesOf {};
template <class L> struct ReplacesOf<L, std::void_t<decltype(L::replaces)>> {
  static constexpr auto replaces = L::replaces;
};
}  // namespace detail

/// A law that can be switched off: when inactive it contributes no force, no
/// stick limit and no describing function, whatever its parameters are, so an
/// inactive candidate is exactly absent from the simulated model.
template <class L, bool SetValued = is_set_valued_v<L>, bool HasStates = has_states_v<L>>
struct Switchable;

template <class L>
struct Switchable<L, false, false> : detail::ReplacesOf<L> {
  static constexpr std::string_view name = L::name;
  L law{};
  bool active = true;
  Power power = L{}.power;

  template <class V> void parameters(V&& visit) { law.parameters(visit); }
  double force(double z, double v) const { return active ? law.force(z, v) : 0.0; }
  double dforce_dz(double z, double v) const { return active ? law.dforce_dz(z, v) : 0.0; }
  double dforce_dv(double z, double v) const { return active ? law.dforce_dv(z, v) : 0.0; }
  Describing describing(double Z, double w) const { return active ? law.describing(Z, w) : Describing{}; }
};

template <class L>
struct Switchable<L, true, false> : detail::ReplacesOf<L> {
  static constexpr std::string_view name = L::name;
  static constexpr bool set_valued = true;
  L law{};
  bool active = true;
  Power power = L{}.power;

  template <class V> void parameters(V&& visit) { law.parameters(visit); }
  double slip_force(double z, double v, int d) const { return active ? law.slip_force(z, v, d) : 0.0; }
  double dslip_dz(double z, double v, int d) const { return active ? law.dslip_dz(z, v, d) : 0.0; }
  double dslip_dv(double z, double v, int d) const { return active ? law.dslip_dv(z, v, d) : 0.0; }
  double stick_limit(int d) const { return active ? law.stick_limit(d) : 0.0; }
  Describing describing(double Z, double w) const { return active ? law.describing(Z, w) : Describing{}; }
};

/// A law with internal states behind a switch: inactive, it exerts no force and
/// its states are held at rest (zero derivative from the rest state).
template <class L>
struct Switchable<L, false, true> : detail::ReplacesOf<L> {
  static constexpr std::string_view name = L::name;
  static constexpr int state_count = L::state_count;
  L law{};
  bool active = true;
  Power power = L{}.power;

  template <class V> void parameters(V&& visit) { law.parameters(visit); }
  void rest_state(double* s) const { law.rest_state(s); }
  void state_derivative(double z, double v, const double* s, double* ds) const {
    if (active) return law.state_derivative(z, v, s, ds);
    for (int i = 0; i < state_count; ++i) ds[i] = 0.0;
  }
  void state_jacobian(double z, double v, const double* s, double* d_dz, double* d_dv, double* d_ds) const {
    if (active) return law.state_jacobian(z, v, s, d_dz, d_dv, d_ds);
    for (int i = 0; i < state_count; ++i) d_dz[i] = d_dv[i] = 0.0;
    for (int i = 0; i < state_count * state_count; ++i) d_ds[i] = 0.0;
  }
  double force(double z, double v, const double* s) const { return active ? law.force(z, v, s) : 0.0; }
  double dforce_dz(double z, double v, const double* s) const { return active ? law.dforce_dz(z, v, s) : 0.0; }
  double dforce_dv(double z, double v, const double* s) const { return active ? law.dforce_dv(z, v, s) : 0.0; }
  void dforce_ds(double z, double v, const double* s, double* df) const {
    if (active) return law.dforce_ds(z, v, s, df);
    for (int i = 0; i < state_count; ++i) df[i] = 0.0;
  }
  double stored_energy(const double* s) const { return active ? law.stored_energy(s) : 0.0; }
  bool states_frozen() const { return !active; }   // the integrators leave them out (integrate.hpp)
  void sliding_state(double z, double v, double* s) const {
    if (active) return law.sliding_state(z, v, s);
    law.rest_state(s);
  }
  Describing describing(double Z, double w) const { return active ? law.describing(Z, w) : Describing{}; }
};

/// A law that is always zero: fills the Stiffness slot of the Oscillator an
/// identified model is simulated with (all of its laws sit in the Damping slot).
struct NoForce {
  static constexpr std::string_view name = "none";
  Power power = Power::stored;
  template <class V> void parameters(V&&) {}
  double force(double, double) const { return 0.0; }
  double dforce_dz(double, double) const { return 0.0; }
  double dforce_dv(double, double) const { return 0.0; }
  Describing describing(double, double) const { return {}; }
};

/// One identifiable parameter: "M" (effective mass) or "law_name.param".
struct ModelParameter {
  std::string name;
  int law = -1;          // index of the owning law, -1 for M
  Bound bound = Bound::any;
  // A parameter bounded positive (a Stribeck velocity, an end-stop gap) cannot
  // switch its law off by going to zero, so it is a shape parameter: started
  // from data-scaled values. Every other parameter is an amplitude (starts at 0).
  bool shape = false;
};

/// The substep counts of a law's state integration along a record, one per sample interval
/// (entry k: the interval ending at sample k). A finite-difference column of the equation error
/// is integrated on the counts of the point it differs from, so that the difference is the
/// parameter's effect alone and not also a change of steps.
using StateSteps = std::vector<std::uint16_t>;

namespace detail {
/// The scale of each state along a sampled motion: the largest |sliding state| over the samples
/// (every 16th), floored at a millionth of the largest state's. A state's absolute error
/// tolerance is the relative tolerance times its scale.
template <int n, class L>
Eigen::Matrix<double, n, 1> state_scales(const L& law, const std::vector<double>& z, const std::vector<double>& v) {
  Eigen::Matrix<double, n, 1> scale = Eigen::Matrix<double, n, 1>::Zero(), s;
  for (std::size_t k = 0; k < z.size(); k += 16) {
    law.sliding_state(z[k], v[k], s.data());
    scale = scale.cwiseMax(s.cwiseAbs());
  }
  const double largest = scale.maxCoeff();
  return scale.cwiseMax(largest > 0.0 ? 1e-6 * largest : 1.0);
}

/// Newton's matrix for the SDIRK's stages: the states' Jacobian J, kept across stages, substeps
/// and intervals (a law's Jacobian can cost several times its rate), and the factors of I - a J,
/// recomputed when J is refreshed or the substep changes.
template <int n>
struct StageMatrix {
  using Mat = Eigen::Matrix<double, n, n>;
  Mat J = Mat::Zero();
  Eigen::PartialPivLU<Mat> lu;
  double a = std::numeric_limits<double>::quiet_NaN();
  void factor(double a_new) {
    if (a_new != a) refactor(a_new);
  }
  void refactor(double a_new) {
    a = a_new;
    lu.compute(Mat::Identity() - a * J);
  }
};

/// A stage of the SDIRK: Y = base + a f(z, v, Y), by simplified Newton from y (solved in place;
/// f becomes the rate there). Solved when the stage equation's residual is below 1e-10 of the
/// states' scale: a test of the equation itself, which a poor Newton matrix cannot pass by taking
/// small steps. J is refreshed at the iterate when the residual falls by less than 20x. False
/// when the residual stops falling or 12 iterations do not solve it: the caller then takes
/// smaller substeps.
template <class Rate, class Vec, int n>
bool sdirk_stage(const Rate& rate, double z, double v, const Vec& base, double a, Vec& y, Vec& f,
                 StageMatrix<n>& m, const Vec& scale) {
  double last = std::numeric_limits<double>::infinity();
  bool refresh = false;
  m.factor(a);
  for (int it = 0; it < 12; ++it) {
    rate(z, v, y, f, refresh ? &m.J : nullptr);
    if (refresh) m.refactor(a);
    const Vec residual = y - base - a * f;
    const double size = residual.cwiseQuotient(scale).cwiseAbs().maxCoeff();
    if (size <= 1e-10) return true;
    if (!(size < last)) return false;   // not falling (or not finite)
    refresh = size > 0.05 * last;
    last = size;
    y -= m.lu.solve(residual);
  }
  return false;
}

/// `count` equal substeps of Alexander's 2-stage SDIRK (order 2, L-stable, stiffly accurate) over
/// one sample interval, z and v linear in it; `f` is the states' rate at s on entry, and at the
/// new s on return (each stage's Newton starts from the state the previous rate predicts). Returns
/// the largest error ratio: the embedded first-order estimate g h (f2 - f1), filtered by
/// (I - g h J)^-1 so it stays bounded where the states are stiff, over the tolerance `tol`
/// (0 without `tol`: steps given, no estimate needed); infinity when a stage's Newton failed.
template <class Rate, class Vec, int n>
double sdirk_interval(const Rate& rate, const double* z, const double* v, double span, int count, Vec& s,
                      Vec& f, StageMatrix<n>& m, const Vec& scale, const Vec* tol) {
  const double g = 1.0 - std::sqrt(0.5), h = span / count, a = g * h;
  const auto at = [&](double x) { return std::array<double, 2>{z[0] + x * (z[1] - z[0]), v[0] + x * (v[1] - v[0])}; };
  double ratio = 0.0;
  for (int q = 0; q < count; ++q) {
    const auto [z1, v1] = at((q + g) / count);
    const auto [z2, v2] = at(double(q + 1) / count);
    Vec y1 = s + a * f, f1;
    if (!sdirk_stage(rate, z1, v1, s, a, y1, f1, m, scale)) return std::numeric_limits<double>::infinity();
    const Vec base = s + (1.0 - g) * h * f1;
    Vec y2 = base + a * f1;
    if (!sdirk_stage(rate, z2, v2, base, a, y2, f, m, scale)) return std::numeric_limits<double>::infinity();
    if (tol) {
      const Vec error = m.lu.solve(a * (f - f1));   // g h (f2 - f1), filtered
      ratio = std::max(ratio, error.cwiseQuotient(*tol).cwiseAbs().maxCoeff());
    }
    s = y2;
  }
  return ratio;
}

/// Adds to F the force of a law with internal states along a sampled motion (z_k, v_k at t_k,
/// z and v linear in between), its states integrated from rest at the first sample: inverse
/// dynamics of friction with memory needs the state history, not the steady-sliding force.
/// Each sample interval takes as many equal SDIRK substeps as its error estimate needs (relative
/// tolerance 3e-3 of each state's scale): one where the states slide on their quasi-steady
/// branch, many through a velocity reversal. With `given`, the counts are those (no control);
/// with `taken`, the counts used are stored there.
template <class L>
void add_force_along(const L& law, const std::vector<double>& t, const std::vector<double>& z, const std::vector<double>& v,
                     std::vector<double>& F, const StateSteps* given = nullptr, StateSteps* taken = nullptr) {
  constexpr int n = L::state_count;
  constexpr int most = 4096;   // substeps per interval
  using Vec = Eigen::Matrix<double, n, 1>;
  using Mat = Eigen::Matrix<double, n, n>;
  if (given && given->size() != t.size()) throw InvalidParameter("add_force_along: step counts of another record");
  Vec dz_, dv_;
  double d_ds[n * n];
  const auto rate = [&](double zz, double vv, const Vec& x, Vec& f, Mat* jac) {
    law.state_derivative(zz, vv, x.data(), f.data());
    if (!jac) return;
    law.state_jacobian(zz, vv, x.data(), dz_.data(), dv_.data(), d_ds);
    for (int i = 0; i < n; ++i) for (int j = 0; j < n; ++j) (*jac)(i, j) = d_ds[i * n + j];
  };
  const Vec scale = state_scales<n>(law, z, v), tol = 3e-3 * scale;
  if (taken) taken->assign(t.size(), 0);
  Vec s, f;
  law.rest_state(s.data());
  if (!t.empty()) F[0] += law.force(z[0], v[0], s.data());
  StageMatrix<n> matrix;
  if (t.size() > 1) rate(z[0], v[0], s, f, &matrix.J);
  int count = 1;
  for (std::size_t k = 1; k < t.size(); ++k) {
    double ratio = 0.0;
    Vec next = s, f_next = f;
    if (given) count = std::max<int>(1, (*given)[k]);
    for (;;) {
      next = s, f_next = f;
      ratio = sdirk_interval(rate, &z[k - 1], &v[k - 1], t[k] - t[k - 1], count, next, f_next, matrix, scale,
                             given ? nullptr : &tol);
      // given counts are kept unless Newton fails on them (a point far from the one that took them)
      if (count >= most || ratio <= 1.0 || (given && ratio < std::numeric_limits<double>::infinity())) break;
      if (ratio == std::numeric_limits<double>::infinity()) {   // Newton failed: half the substep, its matrix from here
        rate(z[k - 1], v[k - 1], s, f, &matrix.J);
        matrix.refactor(matrix.a);
        count = std::min(most, 2 * count);
      } else {   // error ~ h^2
        count = std::min(most, std::max(2 * count, int(std::ceil(1.2 * count * std::sqrt(ratio)))));
      }
    }
    s = next, f = f_next;
    if (taken) (*taken)[k] = std::uint16_t(count);
    F[k] += law.force(z[k], v[k], s.data());
    // the next interval starts from what this one needed (error ~ h^2), at most 4x fewer
    if (!given) count = std::clamp(int(std::ceil(1.25 * count * std::sqrt(ratio))), std::max(1, count / 4), most);
  }
}
}  // namespace detail

/// Optional member of a force law: the laws it generalises, e.g.
///   static constexpr std::array<std::string_view, 2> replaces = {"coulomb_friction", "stribeck_friction"};
/// Identification then also tries the law with those terms switched off.
template <class, class = void> struct has_replaces : std::false_type {};
template <class L>
struct has_replaces<L, std::void_t<decltype(std::string_view(*std::begin(L::replaces)))>> : std::true_type {};
template <class L> std::vector<std::string> replaced_laws() {
  std::vector<std::string> out;
  if constexpr (has_replaces<L>::value)
    for (std::string_view n : L::replaces) out.emplace_back(n);
  return out;
}

/// M z'' + sum of the active laws = drive, with laws Laws... (all switchable).
template <class... Laws>
class IdentifiedModel {
 public:
  using forces_type = Forces<Switchable<Laws>...>;
  static constexpr std::size_t law_count = sizeof...(Laws);

  forces_type forces;
  double m = 1.0;            // kg, mass the base accelerates (drive = -m a_base)
  double M = 1.0;            // kg, effective moving mass (a fitted parameter)

  IdentifiedModel() { for (std::size_t i = 0; i < law_count; ++i) set_active(i, false); }

  static std::vector<std::string> law_names() {
    forces_type f;
    return nlh::law_names(f);
  }
  /// Index of a law by name, -1 if the model has no such law.
  static int law_index(std::string_view name) {
    const auto names = law_names();
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) return int(i);
    return -1;
  }

  /// Calls f(switchable_law) on law number i.
  template <class F> void visit_law(std::size_t i, F&& f) {
    std::size_t k = 0;
    for_each_law(forces, [&](auto& law) { if (k++ == i) f(law); });
  }
  template <class F> void visit_law(std::size_t i, F&& f) const {
    std::size_t k = 0;
    for_each_law(forces, [&](const auto& law) { if (k++ == i) f(law); });
  }

  bool active(std::size_t i) const {
    bool a = false;
    visit_law(i, [&](const auto& law) { a = law.active; });
    return a;
  }
  void set_active(std::size_t i, bool on) { visit_law(i, [&](auto& law) { law.active = on; }); }
  std::vector<std::string> active_law_names() const {
    std::vector<std::string> out;
    const auto names = law_names();
    for (std::size_t i = 0; i < law_count; ++i) if (active(i)) out.push_back(names[i]);
    return out;
  }

  /// All parameters: M first, then every law's, in law order (active or not).
  std::vector<ModelParameter> parameters() const {
    std::vector<ModelParameter> out{{"M", -1, Bound::positive, false}};
    int k = 0;
    forces_type copy = forces;
    for_each_law(copy, [&](auto& law) {
      const std::string prefix = std::string(std::remove_reference_t<decltype(law)>::name) + ".";
      law.parameters([&](const char* n, double&, Bound b) {
        out.push_back({prefix + n, k, b, b == Bound::positive});
      });
      ++k;
    });
    return out;
  }
  std::vector<double> values() const {
    std::vector<double> out{M};
    forces_type copy = forces;
    for_each_law(copy, [&](auto& law) { law.parameters([&](const char*, double& v, Bound) { out.push_back(v); }); });
    return out;
  }
  void set_values(const std::vector<double>& p) {
    std::size_t k = 0;
    M = p.at(k++);
    for_each_law(forces, [&](auto& law) { law.parameters([&](const char*, double& v, Bound) { v = p.at(k++); }); });
  }
  /// Sets one parameter by its name ("M" or "law.param"); false if unknown.
  bool set_value(const std::string& name, double value) {
    const auto ps = parameters();
    auto p = values();
    for (std::size_t i = 0; i < ps.size(); ++i)
      if (ps[i].name == name) { p[i] = value; set_values(p); return true; }
    return false;
  }
  /// name -> value of M and the parameters of the active laws.
  std::map<std::string, double> active_parameters() const {
    std::map<std::string, double> out;
    const auto ps = parameters();
    const auto p = values();
    for (std::size_t i = 0; i < ps.size(); ++i)
      if (ps[i].law < 0 || active(std::size_t(ps[i].law))) out[ps[i].name] = p[i];
    return out;
  }

  /// Force of law i at (z, v) with the exact sign of set-valued laws (inverse dynamics).
  double law_force(std::size_t i, double z, double v) const {
    double f = 0.0;
    visit_law(i, [&](const auto& law) { f = exact_force(law, z, v); });
    return f;
  }
  /// law_force at the (z, v) of every sample (anything with members z and v) into out: one
  /// dispatch to the law for the whole column, whose loop then inlines its force.
  template <class Samples>
  void law_forces(std::size_t i, const Samples& samples, double* out) const {
    visit_law(i, [&](const auto& law) {
      for (std::size_t k = 0; k < samples.size(); ++k) out[k] = exact_force(law, samples[k].z, samples[k].v);
    });
  }
  /// Names of the laws law i generalises (its `replaces` member; empty for a law without one).
  static std::vector<std::string> replaces(std::size_t i) {
    const std::vector<std::vector<std::string>> all{replaced_laws<Laws>()...};
    return i < all.size() ? all[i] : std::vector<std::string>{};
  }
  /// Whether law i has internal states (friction with memory: not a function of (z, z')).
  static bool has_states(std::size_t i) {
    constexpr bool all[] = {has_states_v<Laws>..., false};
    return i < law_count && all[i];
  }
  /// Sum of the active laws' forces along a sampled motion (z_k, v_k at times t_k), exact sign:
  /// a law with internal states has them integrated along the motion from rest at t_0, so its
  /// force is the one that motion produces (inverse dynamics of friction with memory; total_force
  /// gives such a law's steady-sliding force, having no history).
  std::vector<double> total_force_along(const std::vector<double>& t, const std::vector<double>& z,
                                        const std::vector<double>& v) const {
    std::vector<double> F(t.size(), 0.0);
    for (std::size_t i = 0; i < law_count; ++i)
      if (active(i)) add_law_force_along(i, t, z, v, F);
    return F;
  }
  /// Force of law i along a sampled motion (as total_force_along does it; 0 when inactive): the
  /// one place a law's force along a record is computed, by inverse dynamics, equation error
  /// and the residual surface alike.
  /// `given` and `taken`: the substep counts of a law with internal states (detail::add_force_along).
  std::vector<double> law_force_along(std::size_t i, const std::vector<double>& t, const std::vector<double>& z,
                                      const std::vector<double>& v, const StateSteps* given = nullptr,
                                      StateSteps* taken = nullptr) const {
    std::vector<double> F(t.size(), 0.0);
    add_law_force_along(i, t, z, v, F, given, taken);
    return F;
  }
  /// F += the force of law i along the sampled motion.
  void add_law_force_along(std::size_t i, const std::vector<double>& t, const std::vector<double>& z,
                           const std::vector<double>& v, std::vector<double>& F, const StateSteps* given = nullptr,
                           StateSteps* taken = nullptr) const {
    if (z.size() != t.size() || v.size() != t.size() || F.size() != t.size())
      throw InvalidParameter("law_force_along: t, z, v (and the force) differ in length");
    visit_law(i, [&](const auto& law) {
      if (!law.active) return;
      if constexpr (has_states_v<std::decay_t<decltype(law)>>) {
        detail::add_force_along(law, t, z, v, F, given, taken);
      } else {
        for (std::size_t k = 0; k < t.size(); ++k) F[k] += exact_force(law, z[k], v[k]);
      }
    });
  }
  /// Sum of the active laws' forces at (z, v) leaving out the laws with internal states (whose
  /// force needs the history: law_force_along).
  double total_force_without_states(double z, double v) const {
    double f = 0.0;
    for_each_law(forces, [&](const auto& law) {
      if constexpr (!has_states_v<std::decay_t<decltype(law)>>) f += exact_force(law, z, v);
    });
    return f;
  }
  /// Sum of the active laws' forces at (z, v), exact sign.
  double total_force(double z, double v) const {
    double f = 0.0;
    for_each_law(forces, [&](const auto& law) { f += exact_force(law, z, v); });
    return f;
  }
};

/// The default law list: the paper's starting laws and every candidate effect - every law
/// of the list (forces/all.hpp), the friction laws with memory included (the loop tries laws
/// with internal states only when the start model's residual shows memory, see
/// IdentifyOptions::memory_laws: they cost a stiff BDF integration per simulation).
/// Extra laws are appended: DefaultModel<MyLaw> identifies MyLaw as a candidate too.
using DefaultLaws = AllLaws;
template <class... Extra>
using DefaultModel = apply_t<IdentifiedModel, append_t<DefaultLaws, Extra...>>;

/// The default starting model: inertia + linear viscous + Coulomb + linear stiffness.
inline std::vector<std::string> default_start_laws() {
  return {"linear_damping", "coulomb_friction", "linear_stiffness"};
}

}  // namespace nlh
