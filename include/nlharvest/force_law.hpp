// The force-law concept: the one extension point of nlharvest.
//
// A force law is a plain struct. Everything a solver needs is asked of the law
// itself, so a new law is one header and every layer (time integration,
// harmonic balance, identification, apps) picks it up:
//
//   struct MyLaw {
//     static constexpr std::string_view name = "my_law";   // used in reports/CSV
//     Power power = Power::lost;                           // harvested, lost or stored
//     double c;                                            // parameters, SI units
//     template <class Visit> void parameters(Visit&& v) { v("c", c, Bound::nonnegative); }
//     static constexpr std::array<std::string_view, 1> units = {"N s/m"};  // optional, in parameters() order
//     // smooth laws:
//     double force(double z, double v) const;
//     double dforce_dz(double z, double v) const;
//     double dforce_dv(double z, double v) const;
//     // first-harmonic describing function for z = Z cos(th), v = -w Z sin(th):
//     Describing describing(double Z, double w) const;
//   };
//
// A set-valued law (Coulomb-like, sgn(v)) sets `static constexpr bool
// set_valued = true` and gives, instead of force(z, v):
//     double slip_force(double z, double v, int direction) const;  // sliding in +1/-1
//     double dslip_dz(double z, double v, int direction) const;
//     double dslip_dv(double z, double v, int direction) const;
//     double stick_limit(int direction) const; // largest |force| it holds before slipping that way
// Its tanh regularisation is derived from slip_force (see regularised_force).
//
// A law with internal states (friction with memory: Dahl, LuGre, Maxwell-slip)
// is smooth and sets `static constexpr int state_count = N` (N > 0); with
// `s` pointing at its N states it gives, instead of force(z, v):
//     void rest_state(double* s) const;             // the states before any motion
//     void state_derivative(double z, double v, const double* s, double* ds) const;
//     void state_jacobian(double z, double v, const double* s,
//                         double* d_dz, double* d_dv, double* d_ds) const;  // d_ds[i * N + j] = d ds_i / d s_j
//     double force(double z, double v, const double* s) const;
//     double dforce_dz(double z, double v, const double* s) const;
//     double dforce_dv(double z, double v, const double* s) const;
//     void dforce_ds(double z, double v, const double* s, double* df) const;
//     double stored_energy(const double* s) const;  // J held in the states (bristle strain)
//     void sliding_state(double z, double v, double* s) const;  // the states after long sliding at speed v
// (sliding_state is what inverse dynamics sees: decimated samples carry no state
// history, so there a law with memory acts as its steady-sliding limit.)
// The states are displacement-like (a bristle deflection, m): the integrator
// scales their tolerances, and the steady-state test their periodicity, like z.
// The power the law absorbs is f v = dissipation + d(stored_energy)/dt; solvers
// report the dissipation. Laws without states are untouched (state_count 0).
#pragma once

#include <algorithm>
#include <cmath>
#include <iterator>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

namespace nlh {

/// Where the power a law absorbs goes (Tables 1 and 2 of the paper).
enum class Power { harvested, lost, stored };

inline const char* to_string(Power p) {
  switch (p) {
    case Power::harvested: return "harvested";
    case Power::lost: return "lost";
    case Power::stored: return "stored";
  }
  return "?";
}

/// Sign constraint on a parameter: checked on construction, respected by fits.
enum class Bound { any, nonnegative, positive };

/// First-harmonic equivalent of a force law for z = Z cos(th), v = -w Z sin(th):
/// f ~ offset + stiffness * z + damping * v  (the cos and sin Fourier coefficients).
struct Describing {
  double stiffness = 0.0;  // N/m
  double damping = 0.0;    // N s/m
  double offset = 0.0;     // N (mean force; even nonlinearities, asymmetric friction)
};

inline Describing operator+(Describing a, const Describing& b) {
  a.stiffness += b.stiffness;
  a.damping += b.damping;
  a.offset += b.offset;
  return a;
}

constexpr double pi = 3.14159265358979323846;

/// Thrown for any invalid parameter; the message names it.
struct InvalidParameter : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

inline double require_finite(const char* name, double value) {
  if (!std::isfinite(value))
    throw InvalidParameter(std::string("parameter '") + name + "' must be finite, got " +
                           std::to_string(value));
  return value;
}
inline double require_nonnegative(const char* name, double value) {
  require_finite(name, value);
  if (value < 0.0)
    throw InvalidParameter(std::string("parameter '") + name + "' must be >= 0, got " +
                           std::to_string(value));
  return value;
}
inline double require_positive(const char* name, double value) {
  require_finite(name, value);
  if (!(value > 0.0))
    throw InvalidParameter(std::string("parameter '") + name + "' must be > 0, got " +
                           std::to_string(value));
  return value;
}

// ---- concept detection (ensmallen-style: say in words what is missing) ----
namespace detail {
template <class, class = void> struct has_name : std::false_type {};
template <class L> struct has_name<L, std::void_t<decltype(std::string_view(L::name))>> : std::true_type {};

template <class, class = void> struct is_set_valued : std::false_type {};
template <class L> struct is_set_valued<L, std::enable_if_t<L::set_valued>> : std::true_type {};

template <class, class = void> struct has_force : std::false_type {};
template <class L>
struct has_force<L, std::void_t<decltype(std::declval<const L&>().force(0.0, 0.0)),
                                decltype(std::declval<const L&>().dforce_dz(0.0, 0.0)),
                                decltype(std::declval<const L&>().dforce_dv(0.0, 0.0))>>
    : std::true_type {};

// The same members callable on a non-const law only: a law whose members lack `const`.
template <class, class = void> struct has_mutable_force : std::false_type {};
template <class L>
struct has_mutable_force<L, std::void_t<decltype(std::declval<L&>().force(0.0, 0.0)),
                                        decltype(std::declval<L&>().dforce_dz(0.0, 0.0)),
                                        decltype(std::declval<L&>().dforce_dv(0.0, 0.0))>>
    : std::true_type {};
template <class, class = void> struct has_mutable_describing : std::false_type {};
template <class L>
struct has_mutable_describing<L, std::void_t<decltype(std::declval<L&>().describing(1.0, 1.0))>> : std::true_type {};

template <class, class = void> struct has_slip : std::false_type {};
template <class L>
struct has_slip<L, std::void_t<decltype(std::declval<const L&>().slip_force(0.0, 0.0, 1)),
                               decltype(std::declval<const L&>().dslip_dz(0.0, 0.0, 1)),
                               decltype(std::declval<const L&>().dslip_dv(0.0, 0.0, 1)),
                               decltype(std::declval<const L&>().stick_limit(1))>>
    : std::true_type {};

template <class, class = void> struct state_count_of : std::integral_constant<int, 0> {};
template <class L>
struct state_count_of<L, std::void_t<decltype(L::state_count)>> : std::integral_constant<int, int(L::state_count)> {};

// Probes of the state members, evaluated with null pointers in unevaluated context only.
inline constexpr const double* cnull = nullptr;
inline constexpr double* mnull = nullptr;
template <class, class = void> struct has_state_dynamics : std::false_type {};
template <class L>
struct has_state_dynamics<
    L, std::void_t<decltype(std::declval<const L&>().rest_state(mnull)),
                   decltype(std::declval<const L&>().state_derivative(0.0, 0.0, cnull, mnull)),
                   decltype(std::declval<const L&>().state_jacobian(0.0, 0.0, cnull, mnull, mnull, mnull))>>
    : std::true_type {};
template <class, class = void> struct has_state_force : std::false_type {};
template <class L>
struct has_state_force<L, std::void_t<decltype(double(std::declval<const L&>().force(0.0, 0.0, cnull))),
                                      decltype(double(std::declval<const L&>().dforce_dz(0.0, 0.0, cnull))),
                                      decltype(double(std::declval<const L&>().dforce_dv(0.0, 0.0, cnull))),
                                      decltype(std::declval<const L&>().dforce_ds(0.0, 0.0, cnull, mnull))>>
    : std::true_type {};
template <class, class = void> struct has_state_energy : std::false_type {};
template <class L>
struct has_state_energy<L, std::void_t<decltype(double(std::declval<const L&>().stored_energy(cnull))),
                                       decltype(std::declval<const L&>().sliding_state(0.0, 0.0, mnull))>>
    : std::true_type {};

template <class, class = void> struct has_describing : std::false_type {};
template <class L>
struct has_describing<L, std::enable_if_t<std::is_same_v<
                             decltype(std::declval<const L&>().describing(1.0, 1.0)), Describing>>>
    : std::true_type {};

template <class, class = void> struct has_power : std::false_type {};
template <class L>
struct has_power<L, std::enable_if_t<std::is_same_v<
                        std::decay_t<decltype(std::declval<const L&>().power)>, Power>>>
    : std::true_type {};

struct ParameterProbe {
  void operator()(const char*, double&, Bound) const {}
};
template <class, class = void> struct has_parameters : std::false_type {};
template <class L>
struct has_parameters<L, std::void_t<decltype(std::declval<L&>().parameters(ParameterProbe{}))>>
    : std::true_type {};
}  // namespace detail

template <class L>
inline constexpr bool is_set_valued_v = detail::is_set_valued<L>::value;
/// Number of internal states of a law (0 for laws without memory).
template <class L>
inline constexpr int state_count_v = detail::state_count_of<L>::value;
template <class L>
inline constexpr bool has_states_v = state_count_v<L> > 0;

/// Checks the force-law concept in one place; each message says what is missing.
template <class L>
constexpr bool check_force_law() {
  static_assert(detail::has_name<L>::value,
                "A force law needs `static constexpr std::string_view name` (used in reports and CSV).");
  static_assert(detail::has_power<L>::value,
                "A force law needs a member `Power power` saying whether its power is harvested, lost or stored.");
  static_assert(detail::has_parameters<L>::value,
                "A force law needs `template <class V> void parameters(V&& visit)` calling visit(name, value&, Bound) "
                "for each parameter, so identification can vary it.");
  static_assert((detail::has_describing<L>::value || !detail::has_mutable_describing<L>::value) &&
                    (detail::has_force<L>::value || !detail::has_mutable_force<L>::value),
                "A force law's describing(Z, w) (returning nlh::Describing) and a smooth law's force(z, v), "
                "dforce_dz(z, v) and dforce_dv(z, v) must be const member functions: solvers hold laws by const "
                "reference.");
  static_assert(detail::has_describing<L>::value,
                "A force law needs `Describing describing(double Z, double w) const`, its first-harmonic "
                "equivalent, for harmonic balance.");
  if constexpr (has_states_v<L>) {
    static_assert(!is_set_valued_v<L>,
                  "A force law with internal states (state_count > 0) is smooth: its states carry the memory a "
                  "set-valued law would need, so it must not set set_valued = true.");
    static_assert(detail::has_state_dynamics<L>::value,
                  "A force law with internal states needs their dynamics: `void rest_state(double* s) const` (before "
                  "any motion), `void state_derivative(double z, double v, const double* s, double* ds) const` and "
                  "`void state_jacobian(double z, double v, const double* s, double* d_dz, double* d_dv, double* d_ds) "
                  "const` (d_ds row-major N x N) for the implicit (BDF/Newton) integration of stiff pre-sliding.");
    static_assert(detail::has_state_force<L>::value,
                  "A force law with internal states needs force(z, v, s), dforce_dz(z, v, s), dforce_dv(z, v, s) and "
                  "`void dforce_ds(double z, double v, const double* s, double* df) const`: its force as a function "
                  "of the motion and of its states, and the force's derivative with respect to each state.");
    static_assert(detail::has_state_energy<L>::value,
                  "A force law with internal states needs `double stored_energy(const double* s) const` (so the "
                  "energy balance can separate dissipation from storage) and `void sliding_state(double z, double v, "
                  "double* s) const`, its states after long sliding at speed v (what inverse dynamics uses).");
  } else if constexpr (is_set_valued_v<L>) {
    static_assert(detail::has_slip<L>::value,
                  "A set-valued force law (set_valued = true) needs slip_force, dslip_dz, dslip_dv (z, v, "
                  "direction) and stick_limit(direction) for exact stick-slip integration.");
  } else {
    static_assert(detail::has_force<L>::value,
                  "A smooth force law needs force(z, v), dforce_dz(z, v) and dforce_dv(z, v); a Coulomb-like "
                  "law sets `static constexpr bool set_valued = true` and gives slip_force instead.");
  }
  return true;
}

namespace detail {
template <class, class = void> struct has_units : std::false_type {};
template <class L>
struct has_units<L, std::void_t<decltype(std::string_view(*std::begin(L::units)))>> : std::true_type {};
}  // namespace detail

/// One parameter of a law as the apps show it.
struct ParameterInfo {
  std::string name;   // as parameters() visits it ("c1")
  Bound bound = Bound::any;
  std::string unit;   // SI unit from the law's optional `units` ("" when it gives none)
};

/// The parameters of law type L, in parameters() order (L must be default-constructible).
template <class L>
std::vector<ParameterInfo> parameter_info() {
  std::vector<ParameterInfo> out;
  L law{};
  law.parameters([&](const char* name, double&, Bound bound) { out.push_back({name, bound, ""}); });
  if constexpr (detail::has_units<L>::value) {
    static_assert(std::size(L::units) > 0, "a law's `units` lists one unit per parameter");
    if (std::size(L::units) != out.size())
      throw std::logic_error(std::string(L::name) + ": `units` must list one unit per parameter");
    for (std::size_t i = 0; i < out.size(); ++i) out[i].unit = std::string(L::units[i]);
  }
  return out;
}

// ---- evaluation that is the same for every law ----

// A set-valued law with sgn(v) replaced by tanh(v/eps): its force and derivatives (what the
// smooth friction phase of Oscillator::forces uses).
namespace detail {
/// A quantity of slip direction +1 and -1 blended by s = tanh(v / eps).
template <class OfDirection>
double tanh_blend(double s, OfDirection&& of_direction) {
  return 0.5 * (1.0 + s) * of_direction(+1) + 0.5 * (1.0 - s) * of_direction(-1);
}
/// tanh(x) as 1 - 2 / (exp(2 x) + 1): accurate to a few ulp of 1, the absolute accuracy the blend
/// 0.5 (1 +- s) and the slope 1 - s^2 need, at exp's cost; std::tanh goes through expm1 for a
/// relative accuracy near 0 that the blend cannot use. Beyond |x| = 20 the result is +-1 in double
/// precision; clamping there keeps exp off its slow overflow and underflow paths (NaN stays NaN).
inline double blend_tanh(double x) {
  x = std::min(std::max(x, -20.0), 20.0);
  return 1.0 - 2.0 / (std::exp(2.0 * x) + 1.0);
}
}  // namespace detail
template <class L>
double regularised_force(const L& law, double z, double v, double eps) {
  return detail::tanh_blend(detail::blend_tanh(v / eps), [&](int d) { return law.slip_force(z, v, d); });
}
/// The regularised force and its derivatives d/dz, d/dv (a Jacobian's or the variational
/// equations' evaluation), sharing one tanh.
struct RegularisedSample {
  double force, dz, dv;
};
template <class L>
RegularisedSample regularised_sample(const L& law, double z, double v, double eps) {
  const double s = detail::blend_tanh(v / eps);
  const double forward = law.slip_force(z, v, +1), backward = law.slip_force(z, v, -1);
  const double ds = (1.0 - s * s) / eps;
  RegularisedSample out;
  out.force = detail::tanh_blend(s, [&](int d) { return d > 0 ? forward : backward; });
  out.dz = detail::tanh_blend(s, [&](int d) { return law.dslip_dz(z, v, d); });
  out.dv = 0.5 * ds * (forward - backward) + detail::tanh_blend(s, [&](int d) { return law.dslip_dv(z, v, d); });
  return out;
}
template <class L>
double regularised_dforce_dz(const L& law, double z, double v, double eps) {
  return regularised_sample(law, z, v, eps).dz;
}
template <class L>
double regularised_dforce_dv(const L& law, double z, double v, double eps) {
  return regularised_sample(law, z, v, eps).dv;
}

/// Force with the exact (set-valued) sign: sgn(0) = 0 for symmetric laws. Used by
/// inverse-dynamics fits and plots, not by the integrator, which resolves v = 0 by events.
template <class L>
double exact_force(const L& law, double z, double v) {
  if constexpr (has_states_v<L>) {  // no state history here: the steady-sliding force
    double s[state_count_v<L>];
    law.sliding_state(z, v, s);
    return law.force(z, v, s);
  } else if constexpr (is_set_valued_v<L>) {
    if (v > 0) return law.slip_force(z, v, +1);
    if (v < 0) return law.slip_force(z, v, -1);
    return 0.5 * (law.slip_force(z, 0.0, +1) + law.slip_force(z, 0.0, -1));
  } else {
    return law.force(z, v);
  }
}

/// Average power a law absorbs over one cycle of z = Z cos(w t). Only the
/// first-harmonic sin component does work over a cycle, so this follows exactly
/// from the describing function: P = 1/2 c_eq w^2 Z^2 (Tables 1 and 2).
template <class L>
double harmonic_power(const L& law, double Z, double w) {
  return 0.5 * law.describing(Z, w).damping * w * w * Z * Z;
}

/// Numerical first-harmonic projection of any law (Gauss-free midpoint rule on
/// n points, spectrally accurate for smooth periodic integrands). Laws without
/// a closed form can call it from their describing(); tests use it to check
/// the closed forms.
template <class L>
Describing numerical_describing(const L& law, double Z, double w, int n = 4096) {
  Describing d;
  if (Z <= 0.0) return d;
  double a0 = 0, a1 = 0, b1 = 0;
  for (int i = 0; i < n; ++i) {
    const double th = 2.0 * pi * (i + 0.5) / n;
    const double z = Z * std::cos(th), v = -w * Z * std::sin(th);
    const double f = exact_force(law, z, v);
    a0 += f;
    a1 += f * std::cos(th);
    b1 += f * std::sin(th);
  }
  d.offset = a0 / n;
  d.stiffness = 2.0 * a1 / n / Z;
  d.damping = -2.0 * b1 / n / (w * Z);
  return d;
}

}  // namespace nlh
