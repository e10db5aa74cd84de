// The list of laws: every force law of nlharvest, in one typelist that the
// identified model, the apps and the law-conformance tests iterate. A new law is
// its header plus one line in AllLaws below; code that must also take laws the
// library does not know (a user's, a test's) takes a LawList parameter and is
// given append_t<AllLaws, MyLaw>.
//
// The order is the identified model's law order (it numbers the laws in reports),
// so new laws go at the end.
#pragma once
#include <cstddef>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "../forces.hpp"
#include "asymmetric_damping.hpp"
#include "asymmetric_stiffness.hpp"
#include "bouc_wen_hysteresis.hpp"
#include "coulomb_friction.hpp"
#include "cubic_spring.hpp"
#include "cubic_viscous.hpp"
#include "dahl_friction.hpp"
#include "end_stops.hpp"
#include "force_offset.hpp"
#include "linear_spring.hpp"
#include "linear_viscous.hpp"
#include "lugre_friction.hpp"
#include "maxwell_slip_friction.hpp"
#include "quadratic_viscous.hpp"
#include "stribeck_friction.hpp"

namespace nlh {

/// A compile-time list of force-law types.
template <class... Laws>
struct LawList {
  static constexpr std::size_t size = sizeof...(Laws);
};

/// Every law of the library.
using AllLaws = LawList<LinearViscous, CoulombFriction, LinearSpring, CubicSpring, CubicViscous, QuadraticViscous,
                        StribeckFriction, ForceOffset, EndStops, AsymmetricDamping, AsymmetricStiffness,
                        DahlFriction, LuGreFriction, MaxwellSlipFriction<>, BoucWenHysteresis>;

/// Stands for a law type in for_each_law_type (a law need not be cheap to construct).
template <class L> struct LawTag { using type = L; };

/// Checks a law for what the list's users need beyond the force-law concept;
/// each message is one sentence saying what is missing.
template <class L>
constexpr bool check_listed_law() {
  static_assert(check_force_law<L>());
  static_assert(std::is_default_constructible_v<L>,
                "A law in a LawList must be default-constructible (give every parameter a default): "
                "identification and the apps create it switched off and then set its parameters by name.");
  static_assert(std::is_copy_constructible_v<L>,
                "A law in a LawList must be copyable: solvers copy the model for every point and thread.");
  return true;
}

namespace detail {
template <class... Lists> struct concat { using type = LawList<>; };
template <class... A> struct concat<LawList<A...>> { using type = LawList<A...>; };
template <class... A, class... B, class... Rest> struct concat<LawList<A...>, LawList<B...>, Rest...> {
  using type = typename concat<LawList<A..., B...>, Rest...>::type;
};

template <class List, template <class> class Keep> struct filter;
template <class... L, template <class> class Keep> struct filter<LawList<L...>, Keep> {
  using type = typename concat<std::conditional_t<Keep<L>::value, LawList<L>, LawList<>>...>::type;
};

template <class List, class L> struct contains;
template <class... Ls, class L> struct contains<LawList<Ls...>, L> : std::disjunction<std::is_same<Ls, L>...> {};

/// What apply_t gives when a law fails check_listed_law: an incomplete type, so the only
/// errors after the check's own sentence are "incomplete type LawFailedItsCheck".
struct LawFailedItsCheck;

template <template <class...> class Target, class List> struct apply;
template <template <class...> class Target, class... L> struct apply<Target, LawList<L...>> {
  static_assert((true && ... && check_listed_law<L>()));
  static constexpr bool constructible = (true && ... && std::is_default_constructible_v<L>);
  using type = std::conditional_t<constructible, Target<L...>, LawFailedItsCheck>;
};

template <class List> struct for_each_type;
template <class... L> struct for_each_type<LawList<L...>> {
  template <class F> static void run(F& f) { (f(LawTag<L>{}), ...); }
};
}  // namespace detail

/// List with Extra... appended.
template <class List, class... Extra>
using append_t = typename detail::concat<List, LawList<Extra...>>::type;

/// The laws of the lists, one list after the other.
template <class... Lists>
using concat_t = typename detail::concat<Lists...>::type;

/// True when the list holds law L.
template <class List, class L>
inline constexpr bool contains_v = detail::contains<List, L>::value;

/// The laws L of List with Keep<L>::value, in list order.
template <class List, template <class> class Keep>
using filter_t = typename detail::filter<List, Keep>::type;

/// Target<L...> for the laws of List, each checked by check_listed_law first.
template <template <class...> class Target, class List>
using apply_t = typename detail::apply<Target, List>::type;

// Traits to filter by.
template <class L> struct without_states : std::bool_constant<!has_states_v<L>> {};
template <class L> struct with_states : std::bool_constant<has_states_v<L>> {};
template <class L> struct set_valued : std::bool_constant<is_set_valued_v<L>> {};

/// The laws of List that are not in Exclude, in list order.
template <class List, class Exclude>
struct without_laws {
  template <class L> struct keep : std::bool_constant<!contains_v<Exclude, L>> {};
  using type = filter_t<List, keep>;
};
template <class List, class Exclude>
using without_laws_t = typename without_laws<List, Exclude>::type;

/// Calls f(LawTag<L>{}) for every law L of List, in order.
template <class List, class F>
void for_each_law_type(F&& f) {
  detail::for_each_type<List>::run(f);
}

/// Names of the laws of List, in order.
template <class List>
std::vector<std::string> list_law_names() {
  std::vector<std::string> names;
  for_each_law_type<List>([&](auto tag) { names.emplace_back(decltype(tag)::type::name); });
  return names;
}

}  // namespace nlh
