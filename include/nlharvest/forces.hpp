// Forces<Laws...>: a sum of force laws, itself usable wherever one law is.
// Solvers never see the sum; they visit the flattened list of laws
// (for_each_law), so nesting Forces<Forces<...>, ...> costs nothing.
#pragma once
#include <algorithm>
#include <string>
#include <tuple>
#include <vector>

#include "force_law.hpp"

namespace nlh {

template <class... Laws>
struct Forces {
  std::tuple<Laws...> laws;
  Forces() = default;
  explicit Forces(Laws... l) : laws(std::move(l)...) {}
};

template <class T> struct is_forces : std::false_type {};
template <class... L> struct is_forces<Forces<L...>> : std::true_type {};

/// Calls f(law) for every law in `x` (a law or a Forces), depth first, in declaration order.
template <class X, class F>
void for_each_law(X& x, F&& f) {
  if constexpr (is_forces<std::remove_const_t<X>>::value) {
    std::apply([&](auto&... law) { (for_each_law(law, f), ...); }, x.laws);
  } else {
    static_assert(check_force_law<std::remove_const_t<X>>());
    f(x);
  }
}

namespace detail {
template <class X> struct total_state_count : std::integral_constant<int, state_count_v<X>> {};
template <class... L>
struct total_state_count<Forces<L...>> : std::integral_constant<int, (0 + ... + total_state_count<L>::value)> {};
}  // namespace detail
/// Number of internal states of a law or a sum: the sum concatenates its laws' states in law order.
template <class X>
inline constexpr int total_state_count_v = detail::total_state_count<std::remove_const_t<X>>::value;

/// Calls f(law, offset) for every law with internal states in `x`, where offset is the
/// index of its first state in the concatenated states of `x` (laws in for_each_law order).
template <class X, class F>
void for_each_law_with_states(X& x, F&& f, int first = 0) {
  int offset = first;
  for_each_law(x, [&](auto& law) {
    using L = std::decay_t<decltype(law)>;
    if constexpr (has_states_v<L>) {
      f(law, offset);
      offset += state_count_v<L>;
    }
  });
}

/// Sum of the first-harmonic describing functions.
template <class X>
Describing describing(const X& x, double Z, double w) {
  Describing d;
  for_each_law(x, [&](const auto& law) {
    const Describing l = law.describing(Z, w);
    d.stiffness += l.stiffness;
    d.damping += l.damping;
    d.offset += l.offset;
  });
  return d;
}

/// Average harvested and lost power over a cycle of z = Z cos(w t), by law role.
struct HarmonicPower {
  double harvested = 0.0;  // W
  double lost = 0.0;       // W
};
template <class X>
HarmonicPower harmonic_power_split(const X& x, double Z, double w) {
  HarmonicPower p;
  for_each_law(x, [&](const auto& law) {
    const double pw = harmonic_power(law, Z, w);
    if (law.power == Power::harvested) p.harvested += pw;
    else if (law.power == Power::lost) p.lost += pw;
  });
  return p;
}

/// Names of the laws, in order (e.g. for reports).
template <class X>
std::vector<std::string> law_names(const X& x) {
  std::vector<std::string> names;
  for_each_law(x, [&](const auto& law) { names.emplace_back(std::remove_reference_t<decltype(law)>::name); });
  return names;
}

/// Visits every parameter as ("law_name.param", value&, Bound). A law that occurs
/// more than once (the rig's three linear dampers) is numbered from its second
/// occurrence on ("linear_damping_2.c1"), so every name is unique.
template <class X, class V>
void for_each_parameter(X& x, V&& visit) {
  std::vector<std::string> seen;
  for_each_law(x, [&](auto& law) {
    const std::string base(std::remove_reference_t<decltype(law)>::name);
    const auto count = 1 + std::count(seen.begin(), seen.end(), base);
    seen.push_back(base);
    const std::string prefix = count == 1 ? base + "." : base + "_" + std::to_string(count) + ".";
    law.parameters([&](const char* name, double& value, Bound bound) { visit(prefix + name, value, bound); });
  });
}

namespace detail {
template <class X> struct any_set_valued : std::bool_constant<is_set_valued_v<X>> {};
template <class... L> struct any_set_valued<Forces<L...>> : std::disjunction<any_set_valued<L>...> {};
}  // namespace detail
/// True when some law in X is set-valued (turns on stick-slip event handling).
template <class X>
inline constexpr bool any_set_valued_v = detail::any_set_valued<X>::value;

}  // namespace nlh
