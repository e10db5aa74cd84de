// Shared set-ups of the identification tests: the loop on virtual-rig records and the checks
// of what it found (the rig's base model and plans are in virtual_rig_fixture.hpp).
// The solvers on the default model are declared `extern template` here and instantiated
// once, in identify_fixture.cpp (the nlh_test_support library): every test translation
// unit that includes this header before calling them compiles a call, not the solver.
#pragma once
#include <nlharvest/identify.hpp>

#include "support/virtual_rig_fixture.hpp"

#include <map>
#include <string>
#include <vector>

namespace nlh {
extern template Identification<DefaultModel<>> identify<DefaultModel<>>(const DataSet&, const IdentifyOptions&);
extern template EquationErrorFit fit_equation_error<DefaultModel<>>(DefaultModel<>&, const DataSet&,
                                                                    const EquationErrorData&,
                                                                    const std::vector<std::size_t>&,
                                                                    const std::vector<std::size_t>&, unsigned);
extern template ResidualSurface residual_surface<DefaultModel<>>(const DefaultModel<>&, const DataSet&,
                                                                 const EquationErrorData&,
                                                                 const ResidualSurfaceOptions&);
extern template Evaluation evaluate<DefaultModel<>>(const DefaultModel<>&, const DataSet&, unsigned, double, Multistep);
extern template std::string summary<DefaultModel<>>(const Identification<DefaultModel<>>&, const std::string&,
                                                    const std::string&);
}  // namespace nlh

namespace nlh::test {
/// The loop on the default model, run on base_rig_records(extra, plan, seed).
template <class Extra>
Identification<DefaultModel<>> identify_with(const Extra& extra, const SteppedSinePlan& plan, unsigned seed) {
  return identify<DefaultModel<>>(make_dataset(base_rig_records(extra, plan, seed)));
}

/// The loop's first added effect is `effect`, and every parameter of `truth` is reported and
/// within 3 standard errors of its true value; `relative_floor` x |value| may be allowed on top
/// (an error the standard errors do not count).
void check_first_effect(const Identification<DefaultModel<>>& id, const std::string& effect,
                        const std::map<std::string, double>& truth, double relative_floor = 0.0);

/// check_first_effect, and the effect at least halves the held-out error.
void check_found(const Identification<DefaultModel<>>& id, const std::string& effect,
                 const std::map<std::string, double>& truth, double relative_floor = 0.0);

/// The loop added no effect, dropped no term and left no residual unexplained.
void check_nothing_added(const Identification<DefaultModel<>>& id);
}  // namespace nlh::test
