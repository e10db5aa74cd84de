// Nonlinear starts. When no linear start explains half of the output, the missing effect is
// strong enough to hide the linear part as well: a strongly hardening decay's frequency drifts
// with its amplitude, a bistable harvester has a negative linear stiffness. A free run of a wrong
// model loses such a record within a few periods, but the equation error sees each law's force
// sample by sample, so it proposes the starts: the start laws with each candidate law, with pairs
// of the best of those, and a sparse regression over every candidate (thresholded least squares,
// as in SINDy). Only laws without internal states are proposed: their forces are columns of the
// measured (z, z'). The loop judges the proposals by output error, like its linear starts.
#pragma once
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "equation_error.hpp"

namespace nlh {

struct NonlinearStartOptions {
  std::size_t singles = 4;       // best single-law proposals kept (by equation error)
  std::size_t pairs_among = 3;   // every pair among this many best single laws is proposed too
  // Sparse regression: a law whose force (rms over the samples) is below this share of the
  // inertial force's is dropped and the rest refitted, until none is.
  double sparse_share = 0.02;
};

template <class Model>
struct ProposedStart {
  std::string name;
  Model model;
  double equation_error_cost = 0;
};

namespace detail {
/// `base` with `laws` switched on (each in place of the laws it generalises), fitted by equation
/// error with the new laws' shape parameters started from the data-scaled grid. A new law's
/// amplitudes collinear with a law already on (base or earlier in `laws`) are held, so of a
/// collinear pair the first carries the force.
template <class Model>
ProposedStart<Model> equation_error_proposal(const Model& base, const std::vector<std::size_t>& laws, const DataSet& d,
                                             const EquationErrorData& ee, const std::vector<std::size_t>& pinned) {
  Model m = base;
  std::string name;
  std::vector<std::size_t> held = pinned, shapes;
  for (std::size_t law : laws) {
    m.set_active(law, true);
    for (const std::string& r : Model::replaces(law))
      if (Model::law_index(r) >= 0) m.set_active(std::size_t(Model::law_index(r)), false);
    for (std::size_t j : collinear_parameters(m, ee, law)) held.push_back(j);
    for (std::size_t j : shape_parameters(m, law)) shapes.push_back(j);
    name += (name.empty() ? "" : " + ") + Model::law_names()[law];
  }
  const EquationErrorFit f = fit_equation_error(m, d, ee, held, shapes);
  return {"equation error with " + name, m, f.cost};
}

/// The rms over the equation-error samples of law `law`'s force.
template <class Model>
double law_force_rms(const Model& m, std::size_t law, const EquationErrorData& ee) {
  double s = 0;
  for (const auto& x : ee.samples) s += std::pow(m.law_force(law, x.z, x.v), 2);
  return std::sqrt(s / double(std::max<std::size_t>(1, ee.samples.size())));
}

/// Sparse regression over `laws` (with the base's active laws): fitted together, the laws whose
/// force is negligible dropped, refitted, until every remaining law's force counts.
template <class Model>
ProposedStart<Model> sparse_proposal(const Model& base, std::vector<std::size_t> laws, const DataSet& d,
                                     const EquationErrorData& ee, const std::vector<std::size_t>& pinned,
                                     double share) {
  double inertia = 0;
  for (const auto& x : ee.samples) inertia += std::pow(base.M * x.a, 2);
  inertia = std::sqrt(inertia / double(std::max<std::size_t>(1, ee.samples.size())));
  for (std::size_t i = 0; i < Model::law_count; ++i)
    if (base.active(i) && std::find(laws.begin(), laws.end(), i) == laws.end()) laws.push_back(i);
  Model off = base;
  for (std::size_t i = 0; i < Model::law_count; ++i) off.set_active(i, false);
  ProposedStart<Model> p = equation_error_proposal(off, laws, d, ee, pinned);
  for (;;) {
    std::vector<std::size_t> kept;
    for (std::size_t law : laws)
      if (law_force_rms(p.model, law, ee) >= share * inertia) kept.push_back(law);
    if (kept.size() == laws.size() || kept.empty()) break;
    laws = kept;
    p = equation_error_proposal(off, laws, d, ee, pinned);
  }
  p.name = "sparse equation error (" + p.name.substr(std::string("equation error with ").size()) + ")";
  return p;
}
}  // namespace detail

/// Nonlinear starts for the model `start` (its active laws are the start laws): the start laws
/// with each candidate law without internal states, with pairs of the best of those, and a sparse
/// regression over all of them; best equation error first. Proposals are fitted side by side on
/// `threads`; the result does not depend on their number.
template <class Model>
std::vector<ProposedStart<Model>> nonlinear_starts(const Model& start, const DataSet& d, const EquationErrorData& ee,
                                                   const std::vector<std::size_t>& candidates,
                                                   const std::vector<std::size_t>& pinned,
                                                   const NonlinearStartOptions& o = {}, unsigned threads = 1) {
  std::vector<std::size_t> laws;
  for (std::size_t c : candidates)
    if (!Model::has_states(c) && !start.active(c)) laws.push_back(c);
  if (laws.empty()) return {};
  std::vector<ProposedStart<Model>> singles(laws.size());
  parallel_for(laws.size(), threads, [&](std::size_t k) {
    singles[k] = detail::equation_error_proposal(start, {laws[k]}, d, ee, pinned);
  });
  std::vector<std::size_t> order(laws.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return singles[a].equation_error_cost < singles[b].equation_error_cost;
  });
  std::vector<std::vector<std::size_t>> pairs;
  for (std::size_t a = 0; a < std::min(o.pairs_among, order.size()); ++a)
    for (std::size_t b = a + 1; b < std::min(o.pairs_among, order.size()); ++b) pairs.push_back({laws[order[a]], laws[order[b]]});
  std::vector<ProposedStart<Model>> more(pairs.size() + 1);
  parallel_for(more.size(), threads, [&](std::size_t k) {
    more[k] = k < pairs.size() ? detail::equation_error_proposal(start, pairs[k], d, ee, pinned)
                               : detail::sparse_proposal(start, laws, d, ee, pinned, o.sparse_share);
  });
  std::vector<ProposedStart<Model>> out;
  for (std::size_t k = 0; k < std::min(o.singles, order.size()); ++k) out.push_back(singles[order[k]]);
  for (auto& p : more) {
    const bool same = std::any_of(out.begin(), out.end(), [&](const ProposedStart<Model>& q) {
      for (std::size_t i = 0; i < Model::law_count; ++i) if (q.model.active(i) != p.model.active(i)) return false;
      return true;
    });
    if (!same) out.push_back(std::move(p));
  }
  std::stable_sort(out.begin(), out.end(), [](const ProposedStart<Model>& a, const ProposedStart<Model>& b) {
    return a.equation_error_cost < b.equation_error_cost;
  });
  return out;
}

}  // namespace nlh
