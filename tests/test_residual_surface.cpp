// The restoring-force surface of the residual: virtual-rig records from a base
// model (linear damping + Coulomb + linear spring) with one planted effect,
// the base model fitted by equation error; the surface must show the planted
// effect's symmetry part, its growth exponent, and name the planted law as the
// top candidate. A clean record must show nothing beyond the noise, the laws
// with internal states included (evaluated along the records' motion).
#include <catch2/catch.hpp>

#include "support/identify_fixture.hpp"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "nlh_app/identify_app.hpp"

using namespace nlh;
using namespace nlh::test;

namespace {
using TestModel = DefaultModel<>;   // holds laws with internal states (friction with memory) among the candidates

template <class Extra>
DataSet records_with(const Extra& extra, unsigned seed) {
  return make_dataset(base_rig_records(extra, stepped_sine_plan({4, 5, 6}, {0.002, 0.004}, 6, 300, 1), seed));
}

TestModel base_model(const DataSet& d, const EquationErrorData& ee) {
  TestModel model;
  model.m = model.M = d.m;
  for (const auto& law : default_start_laws()) model.set_active(std::size_t(TestModel::law_index(law)), true);
  fit_equation_error(model, d, ee);
  return model;
}

template <class Extra>
ResidualSurface surface_with(const Extra& extra, unsigned seed) {
  const DataSet d = records_with(extra, seed);
  const EquationErrorData ee = equation_error_data(d, d.train);
  return residual_surface(base_model(d, ee), d, ee);
}

// parameter: the planted amplitude, which the least-squares fit on the surface must recover to 10%
void check_planted(const ResidualSurface& r, int part, char axis, double exponent, const std::string& law,
                   const std::string& parameter, double value) {
  INFO(describe(r));
  REQUIRE(r.note.empty());
  CHECK(r.beyond_noise);
  CHECK(r.dominates);
  CHECK(r.largest == part);
  if (exponent > 0) CHECK(r.growth.axis == axis);
  CHECK(std::abs(r.growth.exponent - exponent) <= 0.3);
  REQUIRE(!r.candidates.empty());
  CHECK(r.candidates.front().law == law);
  CHECK(r.candidates.front().share >= 0.5);
  REQUIRE(!proposed_candidates(r).empty());
  CHECK(proposed_candidates(r).front().law == law);
  REQUIRE(r.candidates.front().parameters.count(parameter) == 1);
  CHECK(r.candidates.front().parameters.at(parameter) == Approx(value).epsilon(0.1));
  WARN(law << ": surface estimate " << parameter << " = " << r.candidates.front().parameters.at(parameter) << " (planted "
            << value << "), growth exponent " << r.growth.exponent << "; " << describe(r));
}
}  // namespace

TEST_CASE("residual surface: a law with internal states is detected by its state_count") {
  STATIC_REQUIRE(has_internal_state_v<DahlFriction>);
  STATIC_REQUIRE(has_internal_state_v<Switchable<DahlFriction>>);
  STATIC_REQUIRE_FALSE(has_internal_state_v<CoulombFriction>);
  STATIC_REQUIRE_FALSE(has_internal_state_v<Switchable<CubicSpring>>);
}

TEST_CASE("residual surface: planted cubic stiffness is odd in z, grows like z^3, and is named") {
  check_planted(surface_with(CubicSpring{2e6}, 21), odd_z_even_v, 'z', 3.0, "cubic_stiffness",
                "cubic_stiffness.k3", 2e6);
}

TEST_CASE("residual surface: planted quadratic damping is odd in z', grows like z'^2, and is named") {
  check_planted(surface_with(QuadraticViscous{20.0}, 22), even_z_odd_v, 'v', 2.0, "quadratic_damping",
                "quadratic_damping.c2", 20.0);
}

TEST_CASE("residual surface: a planted constant force is even in z and z', constant, and is named") {
  check_planted(surface_with(ForceOffset{0.5}, 23), even_z_even_v, 'v', 0.0, "force_offset", "force_offset.f0", 0.5);
}

TEST_CASE("residual surface: a planted force even in z' grows like |z'| and is named") {
  check_planted(surface_with(AsymmetricDamping{2.0}, 24), even_z_even_v, 'v', 1.0, "asymmetric_damping",
                "asymmetric_damping.c_a", 2.0);
}

TEST_CASE("residual surface: a clean record shows nothing beyond the noise and proposes nothing") {
  const ResidualSurface r = surface_with(NoForce{}, 25);
  INFO(describe(r));
  REQUIRE(r.note.empty());
  CHECK_FALSE(r.dominates);
  CHECK(proposed_candidates(r).empty());
  for (const auto& c : r.candidates) CHECK(c.share < 0.3);
  // the laws with internal states are projected too (their force integrated along the records)
  CHECK(std::any_of(r.candidates.begin(), r.candidates.end(), [](const SurfaceCandidate& c) { return c.law == "dahl_friction"; }));
  // the four parts add up to the missing surface wherever all reflections are filled
  double parts_energy = 0, energy = 0;
  for (const auto& cell : r.cells) {
    if (!std::isfinite(cell.part_N[0])) continue;
    double sum = 0;
    for (double p : cell.part_N) sum += p, parts_energy += p * p;
    energy += cell.missing_N * cell.missing_N;
    CHECK(sum == Approx(cell.missing_N).margin(1e-12));
  }
  CHECK(parts_energy == Approx(energy).epsilon(1e-9));
}

TEST_CASE("residual surface: too few samples give a note, not a crash or a NaN, and bad options are named") {
  const DataSet d = records_with(NoForce{}, 26);
  EquationErrorData ee = equation_error_data(d, d.train);
  const TestModel model = base_model(d, ee);
  ee.samples.resize(40);
  const ResidualSurface r = residual_surface(model, d, ee);
  CHECK(r.note.find("40 moving samples") != std::string::npos);
  CHECK(describe(r).find("not computed") != std::string::npos);
  CHECK(proposed_candidates(r).empty());
  ResidualSurfaceOptions odd;
  odd.max_bins = 15;
  CHECK_THROWS_WITH(residual_surface(model, d, ee, odd), Catch::Contains("max_bins"));
}

TEST_CASE("residual surface: the app writes one CSV row per cell (empty cells blank), the PNG and the report entry") {
  const DataSet d = records_with(CubicSpring{2e6}, 27);
  const EquationErrorData ee = equation_error_data(d, d.train);
  const ResidualSurface r = residual_surface(base_model(d, ee), d, ee);
  REQUIRE(r.note.empty());
  const auto dir = std::filesystem::temp_directory_path() / ("nlh_surface_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  app::write_residual_surface(dir, "residual_surface", r, "start model", true);
  std::ifstream csv(dir / "residual_surface.csv");
  std::string header, line;
  std::getline(csv, header);
  CHECK(header == "z_m,v_m_s,count,F_residual_N,F_residual_se_N,F_missing_N,F_odd_z_odd_v_N,F_odd_z_even_v_N,"
                  "F_even_z_odd_v_N,F_even_z_even_v_N");
  std::size_t rows = 0, empty = 0;
  while (std::getline(csv, line)) {
    ++rows;
    std::vector<std::string> fields;
    std::stringstream in(line);
    for (std::string f; std::getline(in, f, ',');) fields.push_back(f);
    if (fields.size() < 4 || fields[3].empty()) ++empty;   // F_residual_N blank: a cell with too few samples
    CHECK(line.find("nan") == std::string::npos);
  }
  CHECK(rows == r.bins_z * r.bins_v);
  CHECK(empty == rows - r.cells_filled);
  CHECK(std::filesystem::file_size(dir / "residual_surface.png") > 1000);
  const nlohmann::json j = app::residual_surface_json(r);
  CHECK(j["sentence"] == describe(r));
  CHECK(j["largest_part"] == "odd_z_even_v");
  CHECK(j["proposed"][0]["law"] == "cubic_stiffness");
  std::filesystem::remove_all(dir);
}

namespace {
// The memory gate on every excitation kind of the virtual rig: the start laws at the base
// model's values (linear damping, Coulomb friction at the memory law's sliding level, linear
// spring), so the statistic is tested on its own, not on what a fit made of the start.
enum class Kind { stepped_base, stepped_stiff_rig, multisine_force, random_base, chirp_force };

template <class Damping, class Extra>
DataSet memory_records(Kind kind, const Damping& damping, const Extra& extra, unsigned seed) {
  if (kind == Kind::stepped_base || kind == Kind::stepped_stiff_rig) {
    const bool stiff = kind == Kind::stepped_stiff_rig;   // 25-40 Hz tones at 200 Hz: filter lag fills every cell
    const auto plan = stiff ? stepped_sine_plan({25, 30, 35, 40}, {2e-4, 4e-4, 8e-4}, 8, 200, 1)
                            : stepped_sine_plan({4, 5, 6, 7}, {0.002, 0.004, 0.008}, 8, 200, 1);
    const double k = stiff ? 4e4 : k_true;
    return make_dataset(virtual_stepped_sine(m_true, M_true, damping, Forces(LinearSpring{k}, extra), plan, Noise{}, seed));
  }
  BroadbandPlan plan;
  plan.kind = kind == Kind::multisine_force ? ExcitationKind::multisine
              : kind == Kind::random_base   ? ExcitationKind::random
                                            : ExcitationKind::chirp;
  plan.drive = kind == Kind::random_base ? Drive::base_acceleration : Drive::force;
  plan.f_min_hz = kind == Kind::random_base ? 2 : 1;
  plan.f_max_hz = kind == Kind::multisine_force ? 15 : 12;
  plan.amplitude = kind == Kind::multisine_force ? 3 : kind == Kind::random_base ? 0.002 : 5;
  plan.records = 3;
  plan.duration_s = 10;
  plan.sample_rate_hz = 300;
  return make_dataset(virtual_broadband(m_true, M_true, damping, Forces(LinearSpring{k_true}, extra), plan, Noise{}, seed));
}

template <class Damping, class Extra>
ResidualSurface memory_surface(Kind kind, const Damping& damping, const Extra& extra, unsigned seed) {
  const DataSet d = memory_records(kind, damping, extra, seed);
  const EquationErrorData ee = equation_error_data(d, d.train);
  TestModel model;
  model.m = d.m;
  model.M = M_true;
  for (const auto& law : default_start_laws()) model.set_active(std::size_t(TestModel::law_index(law)), true);
  model.set_value("linear_damping.c1", c1_true);
  model.set_value("coulomb_friction.fs", fs_true);
  model.set_value("linear_stiffness.k", kind == Kind::stepped_stiff_rig ? 4e4 : k_true);
  return residual_surface(model, d, ee);
}

const std::vector<Kind>& all_kinds() {
  static const std::vector<Kind> kinds{Kind::stepped_base, Kind::stepped_stiff_rig, Kind::multisine_force,
                                       Kind::random_base, Kind::chirp_force};
  return kinds;
}

template <class Extra>
void check_no_memory(const char* what, const Extra& extra, unsigned seed) {
  for (Kind kind : all_kinds()) {
    const ResidualSurface r = memory_surface(kind, base_damping(), extra, seed++);
    INFO(what << ", excitation " << int(kind) << ": hysteresis share " << r.hysteresis_share << ", lag share "
              << r.lag_share << ", unsigned " << r.history_share << "; " << describe(r));
    WARN(what << ", excitation " << int(kind) << ": hysteresis share " << r.hysteresis_share << ", lag share " << r.lag_share
              << ", chance " << r.history_chance);
    REQUIRE(r.note.empty());
    CHECK_FALSE(surface_shows_memory(r));
  }
}

// Every kind but the stiff rig's stepped sines: there the derivative estimate's frequency-dependent
// error falls with the travel in most cells and hides hysteresis (the gate stays shut and the loop
// tries the laws with states only if the others leave the residual unexplained).
template <class MemoryLaw>
void check_memory(const char* what, const MemoryLaw& law, unsigned seed) {
  for (Kind kind : all_kinds()) {
    if (kind == Kind::stepped_stiff_rig) continue;
    const ResidualSurface r = memory_surface(kind, Forces(LinearViscous{c1_true}, law), NoForce{}, seed++);
    INFO(what << ", excitation " << int(kind) << ": hysteresis share " << r.hysteresis_share << ", lag share "
              << r.lag_share << "; " << describe(r));
    WARN(what << ", excitation " << int(kind) << ": hysteresis share " << r.hysteresis_share << ", lag share " << r.lag_share
              << ", chance " << r.history_chance);
    REQUIRE(r.note.empty());
    CHECK(surface_shows_memory(r));
  }
}
}  // namespace

TEST_CASE("residual surface memory gate: no memory read into memoryless records of any excitation kind") {
  check_no_memory("linear rig", NoForce{}, 41);
  check_no_memory("cubic stiffness", CubicSpring{2e6}, 51);
  check_no_memory("quadratic damping", QuadraticViscous{20.0}, 61);
  check_no_memory("end stops", EndStops{2e5, 0.004}, 71);
  check_no_memory("asymmetric damping", AsymmetricDamping{1.5}, 81);
}

TEST_CASE("residual surface memory gate: memory found in hysteresis records of every excitation kind") {
  check_memory("Dahl", DahlFriction{1.0, 5e-4}, 91);
  check_memory("LuGre", [] { LuGreFriction l; l.fc = 1.0; l.z_ps = 3e-4; return l; }(), 101);
  check_memory("Maxwell-slip", [] { MaxwellSlipFriction<> l; l.fc = 1.0; l.z_ps = 1e-3; return l; }(), 111);
  check_memory("Bouc-Wen", [] { BoucWenHysteresis l; l.fy = 1.0; l.z_y = 1e-3; l.n_excess = 1.0; l.u = 0.5; return l; }(), 121);
}
