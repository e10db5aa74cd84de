// The nlh_test_support library: the identification solvers on the default model, instantiated
// here once for every test program, and the shared checks of tests/support/identify_fixture.hpp.
#include "support/identify_fixture.hpp"

#include <catch2/catch.hpp>

#include <cmath>

namespace nlh {
template Identification<DefaultModel<>> identify<DefaultModel<>>(const DataSet&, const IdentifyOptions&);
template EquationErrorFit fit_equation_error<DefaultModel<>>(DefaultModel<>&, const DataSet&, const EquationErrorData&,
                                                             const std::vector<std::size_t>&,
                                                             const std::vector<std::size_t>&, unsigned);
template ResidualSurface residual_surface<DefaultModel<>>(const DefaultModel<>&, const DataSet&,
                                                          const EquationErrorData&, const ResidualSurfaceOptions&);
template Evaluation evaluate<DefaultModel<>>(const DefaultModel<>&, const DataSet&, unsigned, double, Multistep);
template std::string summary<DefaultModel<>>(const Identification<DefaultModel<>>&, const std::string&,
                                             const std::string&);
}  // namespace nlh

namespace nlh::test {
void check_first_effect(const Identification<DefaultModel<>>& id, const std::string& effect,
                        const std::map<std::string, double>& truth, double relative_floor) {
  INFO(summary(id));
  REQUIRE(id.effects_added.size() >= 1);
  CHECK(id.effects_added.front() == effect);
  for (const auto& [name, value] : truth) {
    REQUIRE(id.after.parameters.count(name) == 1);
    const auto& p = id.after.parameters.at(name);
    INFO(name << " = " << p.value << " +- " << p.standard_error << " (true " << value << ")");
    CHECK(std::abs(p.value - value) <= 3.0 * p.standard_error + relative_floor * std::abs(value));
  }
}

void check_found(const Identification<DefaultModel<>>& id, const std::string& effect,
                 const std::map<std::string, double>& truth, double relative_floor) {
  check_first_effect(id, effect, truth, relative_floor);
  INFO(summary(id));
  CHECK(id.after.errors.holdout <= 0.5 * id.before.errors.holdout);
}

void check_nothing_added(const Identification<DefaultModel<>>& id) {
  INFO(summary(id));
  CHECK(id.effects_added.empty());
  CHECK(id.terms_dropped.empty());
  CHECK_FALSE(id.unexplained_residual);
}
}  // namespace nlh::test
