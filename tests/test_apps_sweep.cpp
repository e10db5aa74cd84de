// nlh-sweep and nlh-level: bad flags end with one line naming the flag and a non-zero
// exit; good runs write the documented CSV; shards concatenate to one run; results
// do not depend on the thread count.
#include <catch2/catch.hpp>

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlharvest/table.hpp>

#include "nlh_app/sweep.hpp"

namespace fs = std::filesystem;

namespace {
std::string bin(const std::string& app) {
  const char* dir = std::getenv("NLH_BIN");
  return (dir ? std::string(dir) : std::string(NLH_BINARY_DIR) + "/apps") + "/" + app;
}
fs::path scratch() {
  const fs::path d = fs::temp_directory_path() / ("nlh_test_apps_sweep_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}
std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
struct Run {
  int code;
  std::string out, err;
};
Run run(const std::string& app, const std::string& args) {
  const fs::path d = scratch();
  const std::string cmd = bin(app) + " " + args + " >" + (d / "out").string() + " 2>" + (d / "err").string();
  const int status = std::system(cmd.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(d / "out"), slurp(d / "err")};
}
const std::string model = "--mass 1 --stiffness 39.4784176 --c1 1.343 --fs 1 ";
}  // namespace

TEST_CASE("nlh-sweep: bad flags exit non-zero with one line naming the flag") {
  struct Bad {
    std::string args, flag;
  };
  const Bad cases[] = {
      {model + "--Y 0.2 --Omega 0.5:1.5:5 --method spline", "--method"},
      {model + "--Y 0.2 --Omega 0.5:1.5:5 --method time:tanh=-1", "--method"},
      {model + "--Y 0.2 --Omega 0.5:1.5:5 --method hb:H=0", "--method"},
      {model + "--Y 0.2 --Omega 0.5:1.5:5 --method hb:H=x", "--method"},
      {"--mass -1 --stiffness 39 --Y 0.2 --Omega 1", "--mass"},
      {"--mass 1 --effective-mass 0 --stiffness 39 --Y 0.2 --Omega 1", "--effective-mass"},
      {model + "--Y 0.2 --Omega 1.5:0.5:5", "--Omega"},
      {model + "--Y 0.2 --Omega 1:1:5", "--Omega"},
      {model + "--Y 0.2 --Omega 0", "--Omega"},
      {model + "--Y 0.2 --Omega -1:2:4", "--Omega"},
      {model + "--Y 0.2 --Omega nan", "--Omega"},
      {model + "--Y 0.2 --Omega 0.5:1.5:0", "--Omega"},
      {"--mass 1 --stiffness 39 --c1 nan --Y 0.2 --Omega 1", "--c1"},
      {"--mass 1 --stiffness 39 --fs -1 --Y 0.2 --Omega 1", "--fs"},
      {model + "--Y -0.2 --Omega 1", "--Y"},
      {model + "--Y 0.2 --Omega 1 --shard 3/2", "--shard"},
      {model + "--Y 0.2 --Omega 1 --c1-role maybe", "--c1-role"},
      {"--stiffness 39 --Y 0.2 --Omega 1", "--mass"},
  };
  for (const Bad& b : cases) {
    const Run r = run("nlh-sweep", b.args);
    INFO(b.args << "\nstderr: " << r.err);
    CHECK(r.code != 0);
    CHECK(r.err.find(b.flag) != std::string::npos);
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK(r.out.empty());
  }
  const Run level = run("nlh-level", model + "--Omega 1:2:3 --Y 0.1:0.2:3");
  CHECK(level.code != 0);
  CHECK(level.err.find("--Omega") != std::string::npos);
}

TEST_CASE("nlh-sweep and nlh-level: a good run writes the CSV header and one row per point") {
  const fs::path d = scratch();
  for (const std::string method : {"hb", "hb:H=5", "time:exact", "time:tanh=1e-3"}) {
    const fs::path csv = d / "sweep.csv";
    const Run r = run("nlh-sweep", model + "--Y 0.246 --Omega 0.5:1.5:7 --method " + method + " --out " + csv.string());
    INFO(method << ": " << r.err);
    REQUIRE(r.code == 0);
    const nlh::Table t = nlh::read_table(csv.string());
    const std::vector<std::string> head(t.names.begin(), t.names.begin() + 8);
    CHECK(head ==
          std::vector<std::string>{"Omega", "f_hz", "omega_rad_s", "Y_m", "Z_m", "Z_over_Y", "P_harvest_W", "P_loss_W"});
    CHECK(t.has("stick_fraction"));
    CHECK(t.has("z_mean_m"));
    CHECK(t.column("solution") == std::vector<double>(7, 1.0));  // one orbit per frequency: no fold here
    REQUIRE(t.rows() == 7);
    CHECK(t.column("Omega").front() == Approx(0.5));
    CHECK(t.column("Omega").back() == Approx(1.5));
    CHECK(t.column("omega_rad_s")[3] == Approx(2 * nlh::pi));
    CHECK(t.column("f_hz")[3] == Approx(1.0));  // wn = 2 pi rad/s
    CHECK(t.column("Z_m")[3] == Approx(1.0).epsilon(0.01));  // the calibrated Lin + Coulomb model
  }
  const fs::path level = d / "level.csv";
  const Run r = run("nlh-level", model + "--Omega 1 --Y 0.01:0.246:5 --out " + level.string());
  REQUIRE(r.code == 0);
  const nlh::Table t = nlh::read_table(level.string());
  REQUIRE(t.rows() == 5);
  CHECK(t.column("Z_m").front() == 0.0);  // below the HB threshold
  CHECK(t.column("Z_m").back() == Approx(1.0).epsilon(0.01));
}

TEST_CASE("nlh-sweep: shards concatenate to the full run; stdout without --out") {
  const std::string args = model + "--Y 0.1 --Omega 0.4:2:9 --method time:exact";
  const Run full = run("nlh-sweep", args);
  REQUIRE(full.code == 0);
  std::string joined;
  for (int k = 1; k <= 3; ++k) {
    const Run part = run("nlh-sweep", args + " --shard " + std::to_string(k) + "/3 --threads 1");
    REQUIRE(part.code == 0);
    joined += part.out;
  }
  CHECK(joined == full.out);
  CHECK(std::count(full.out.begin(), full.out.end(), '\n') == 10);
}

TEST_CASE("nlh-sweep --law: the short flags are shorthands; a law named by --law is switched on") {
  const std::string tail = "--Y 0.246 --Omega 0.5:1.5:5 --method hb:H=3";
  const Run shorthand = run("nlh-sweep", "--mass 1 --stiffness 39.48 --c1 0.77 --c3 0.0195 --k3 3 --fs 0.5 " + tail);
  const Run generic = run("nlh-sweep", "--mass 1 --stiffness 39.48 --law linear_damping.c1=0.77 "
                                       "--law cubic_damping.c3=0.0195 --law cubic_stiffness.k3=3 "
                                       "--law coulomb_friction.fs=0.5 " + tail);
  REQUIRE(shorthand.code == 0);
  CHECK(generic.out == shorthand.out);  // c1 is lost in both (c3 > 0, --c1-role auto)
  const Run plain = run("nlh-sweep", model + tail);
  const Run with_c2 = run("nlh-sweep", model + "--law quadratic_damping.c2=0.5 " + tail);
  REQUIRE(with_c2.code == 0);
  CHECK(with_c2.out != plain.out);
}

TEST_CASE("run_sweep: the same results on one thread and on two") {
  using namespace nlh::app;
  ModelFlags f;
  f.mass = 1.0;
  f.stiffness = 4 * nlh::pi * nlh::pi;
  f.c3 = 0.0195;
  f.c1 = 0.77;
  f.fs = 1.0;
  const SweepOscillator base = make_oscillator(f);
  CHECK(std::get<nlh::LinearViscous>(base.damping.laws).power == nlh::Power::lost);  // c1 lost when c3 > 0
  std::vector<std::pair<double, double>> wY;
  for (int i = 0; i < 8; ++i) wY.emplace_back((0.3 + 0.3 * i) * 2 * nlh::pi, 0.2);
  const Method method = parse_method("--method", "time:exact");
  const auto one = run_sweep(base, wY, method, 1), two = run_sweep(base, wY, method, 2);
  for (std::size_t i = 0; i < wY.size(); ++i) {
    CHECK(one[i].Z == two[i].Z);
    CHECK(one[i].P_harvest == two[i].P_harvest);
    CHECK(one[i].Omega == Approx(0.3 + 0.3 * double(i)));
  }
}

TEST_CASE("nlh-paper: a coarse run writes every table, figure CSV and PNG; bad flags name the flag") {
  const fs::path d = scratch() / "paper";
  const Run r = run("nlh-paper", "--out " + d.string() + " --frequency-points 6 --level-points 6");
  INFO(r.err);
  REQUIRE(r.code == 0);
  for (const char* f : {"table3.csv", "table4.csv", "fig2a.csv", "fig2b.csv", "fig3a.csv", "fig3b.csv", "fig4a.csv",
                        "fig4b.csv", "fig5a.csv", "fig5b.csv", "fig2.png", "fig3.png", "fig4.png", "fig5.png",
                        "hb_error.csv", "hb_error.md", "hb_error.png"}) {
    INFO(f);
    CHECK(fs::file_size(d / f) > 0);
  }
  const nlh::Table fig2a = nlh::read_table((d / "fig2a.csv").string());
  CHECK(fig2a.rows() == 6);
  CHECK(fig2a.has("Z_over_Y_cubic_hb"));
  CHECK(fig2a.has("Z_over_Y_cubic_time"));
  CHECK(r.out.find("| Lin + Coulomb | 1.347 | 0 | 1 | 1.347 |") != std::string::npos);
  CHECK(r.out.find("| Polynomial | 0.77 | 0.0263 |") != std::string::npos);
  const Run bad = run("nlh-paper", "--out " + d.string() + " --frequency-points 1");
  CHECK(bad.code != 0);
  CHECK(bad.err.find("--frequency-points") != std::string::npos);
}

namespace {
const std::string bistable = "--mass 1 --stiffness -10 --k3 10 --c1 0.5 --fs 0.2 ";
nlh::Table table_of(const std::string& csv) {
  std::istringstream in(csv);
  return nlh::parse_table(in, "stdout");
}
/// The rows of a table whose column `name` equals `value` (to 1e-9).
std::vector<std::size_t> rows_where(const nlh::Table& t, const std::string& name, double value) {
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < t.rows(); ++i)
    if (std::abs(t.column(name)[i] - value) < 1e-9) out.push_back(i);
  return out;
}
}  // namespace

TEST_CASE("nlh-sweep: the bistable harvester by exact time integration, Z = 2.072 m, stable") {
  const Run r = run("nlh-sweep", "--mass 1 --stiffness -10 --k3 10 --c1 0.5 --fs 0.2 --Y 0.5 "
                                 "--frequency-hz 0.636619772:0.636619772:1 --method time:exact");
  INFO(r.err);
  REQUIRE(r.code == 0);
  const nlh::Table t = table_of(r.out);
  REQUIRE(t.rows() == 1);
  CHECK(!t.has("Omega"));  // k <= 0: no natural frequency, so no frequency ratio
  CHECK(t.names.front() == "f_hz");
  CHECK(t.column("omega_rad_s")[0] == Approx(4.0).epsilon(1e-9));
  CHECK(t.column("Z_m")[0] == Approx(2.072).margin(5e-4));
  CHECK(std::abs(t.column("z_mean_m")[0]) < 1e-6);  // cross-well: centred on the saddle
  CHECK(t.column("stable")[0] == 1);
  CHECK(t.column("floquet_max")[0] < 1.0);
  WARN("nlh-sweep bistable time:exact: " << r.out);
}

TEST_CASE("nlh-sweep: a point with no periodic steady state is flagged, the others are kept") {
  // A twin-well Duffing oscillator: periodic intra-well motion at 0.1 Hz, cross-well motion that
  // never repeats at 0.2 Hz.
  const Run r = run("nlh-sweep", "--mass 1 --stiffness -1 --k3 1 --c1 0.25 --Y 0.3 --frequency-hz 0.1:0.2:2 "
                                 "--method time:exact");
  INFO(r.err);
  REQUIRE(r.code == 0);
  const nlh::Table t = table_of(r.out);
  REQUIRE(t.rows() == 2);
  CHECK(t.column("periodic")[0] == 1);
  CHECK(t.column("stable")[0] == 1);
  CHECK(t.column("periodic")[1] == 0);
  CHECK(t.column("stable")[1] == -1);  // no orbit, no Floquet multipliers
  CHECK(t.column("floquet_max")[1] == -1);
  CHECK(t.column("Z_m")[1] > 0.3);     // the motion's range crosses both wells (at z = -1 and 1)
  CHECK(std::abs(t.column("z_mean_m")[1]) < 0.5);
  CHECK(t.column("P_harvest_W")[1] > 0);
  CHECK(r.err.find("no periodic steady state at f = 0.2 Hz") != std::string::npos);
  // The library's default still refuses to call such a motion a steady state.
  nlh::app::ModelFlags f;
  f.mass = 1.0, f.stiffness = -1.0, f.k3 = 1.0, f.c1 = 0.25;
  nlh::SteadyStateOptions o;
  o.max_periods = 2000;
  CHECK_THROWS_AS(nlh::steady_state(nlh::app::at(nlh::app::make_oscillator(f), 2 * nlh::pi * 0.2, 0.3), o),
                  nlh::SteadyStateError);
  o.unsettled = nlh::SteadyStateOptions::Unsettled::summarise;
  const nlh::SteadyState s = nlh::steady_state(nlh::app::at(nlh::app::make_oscillator(f), 2 * nlh::pi * 0.2, 0.3), o);
  CHECK(!s.periodic);
  CHECK(!s.stability_computed);
  CHECK(s.periods >= 2000 + o.unsettled_periods);  // plus the shooting trials
}

TEST_CASE("nlh-sweep and nlh-level: stiffness and frequency flags are checked, errors name the flags") {
  struct Bad {
    std::string app, args, must_contain;
  };
  const Bad cases[] = {
      {"nlh-sweep", "--mass 1 --stiffness -10 --c1 0.5 --Y 0.5 --frequency-hz 0.6", "--stiffness with --k3"},
      {"nlh-sweep", "--mass 1 --stiffness -10 --k3 -1 --c1 0.5 --Y 0.5 --frequency-hz 0.6", "k3 > 0"},
      {"nlh-sweep", "--mass 1 --stiffness 0 --c1 0.5 --Y 0.5 --frequency-hz 0.6", "no restoring force"},
      {"nlh-sweep", bistable + "--Y 0.5 --Omega 1", "--Omega: Omega = w / wn needs the natural frequency"},
      {"nlh-sweep", model + "--Y 0.5 --Omega 1 --frequency-hz 1", "exactly one of them (both were given)"},
      {"nlh-sweep", model + "--Y 0.5", "exactly one of them (neither was given)"},
      {"nlh-sweep", model + "--Y 0.5 --frequency-hz 0", "--frequency-hz: must be > 0"},
      {"nlh-sweep", model + "--Y 0.5 --frequency-hz 2:1:3", "--frequency-hz: empty range"},
      {"nlh-level", bistable + "--Y 0.1:0.5:3 --frequency-hz 0.5:1:2", "--frequency-hz: expected one VALUE"},
      {"nlh-virtual-rig", "--out " + (scratch() / "rig").string() + " --stiffness -10 --c1 0.5", "--k3 > 0"},
  };
  for (const Bad& b : cases) {
    const Run r = run(b.app, b.args);
    INFO(b.app << " " << b.args << "\nstderr: " << r.err);
    CHECK(r.code == 2);
    CHECK(r.err.find(b.must_contain) != std::string::npos);
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK(r.out.empty());
  }
}

TEST_CASE("nlh-sweep: --frequency-hz gives the --Omega sweep; nlh-level takes one frequency in Hz") {
  const double wn = std::sqrt(39.4784176), f0 = wn / (2 * nlh::pi);
  char hz[96];
  std::snprintf(hz, sizeof hz, "--frequency-hz %.12g:%.12g:5", 0.5 * f0, 1.5 * f0);
  const Run by_ratio = run("nlh-sweep", model + "--Y 0.246 --Omega 0.5:1.5:5 --method hb:H=3");
  const Run by_hz = run("nlh-sweep", model + "--Y 0.246 --method hb:H=3 " + hz);
  REQUIRE(by_ratio.code == 0);
  REQUIRE(by_hz.code == 0);
  const nlh::Table a = table_of(by_ratio.out), b = table_of(by_hz.out);
  REQUIRE(a.rows() == 5);
  REQUIRE(b.rows() == 5);
  for (std::size_t i = 0; i < 5; ++i) {
    CHECK(b.column("Omega")[i] == Approx(a.column("Omega")[i]).epsilon(1e-9));
    CHECK(b.column("f_hz")[i] * 2 * nlh::pi == Approx(b.column("omega_rad_s")[i]).epsilon(1e-9));
    CHECK(b.column("Z_m")[i] == Approx(a.column("Z_m")[i]).epsilon(1e-8));
  }
  // (at 4 rad/s the bistable model's motion is chaotic for Y ~ 0.2 - 0.3 m: no periodic steady state)
  const Run level = run("nlh-level", bistable + "--frequency-hz 0.636619772 --Y 0.4:0.5:3 --method time:exact");
  INFO(level.err);
  REQUIRE(level.code == 0);
  const nlh::Table t = table_of(level.out);
  REQUIRE(t.rows() == 3);
  CHECK(!t.has("Omega"));
  CHECK(t.column("Z_m").back() == Approx(2.072).margin(5e-4));
  CHECK(t.column("stable") == std::vector<double>(3, 1.0));
}

TEST_CASE("nlh-sweep through a Duffing fold: HB gives all three orbits, the middle one unstable") {
  // Hardening Duffing (k3 = 20 N/m^3, c1 0.3, Y 0.1 m): first-harmonic HB has three orbits at
  // Omega = 1.5 (Z = 0.182, 1.733, 1.882 m), the middle one between the folds (test_integrator).
  const std::string duffing = "--mass 1 --stiffness 39.4784176 --k3 20 --c1 0.3 --Y 0.1 ";
  const Run fh = run("nlh-sweep", duffing + "--Omega 1.5 --method hb");
  REQUIRE(fh.code == 0);
  const nlh::Table f = table_of(fh.out);
  REQUIRE(f.rows() == 3);
  CHECK(f.column("Z_m")[0] == Approx(0.182).epsilon(0.01));
  CHECK(f.column("Z_m")[1] == Approx(1.733).epsilon(0.01));
  CHECK(f.column("Z_m")[2] == Approx(1.882).epsilon(0.01));
  CHECK(f.column("solution") == std::vector<double>{1, 2, 3});

  const Run mh = run("nlh-sweep", duffing + "--Omega 0.8:1.8:11 --method hb:H=5");
  REQUIRE(mh.code == 0);
  const nlh::Table t = table_of(mh.out);
  int one = 0, three = 0;
  for (int i = 0; i <= 10; ++i) {
    const double Omega = 0.8 + 0.1 * i;
    const std::vector<std::size_t> rows = rows_where(t, "Omega", Omega);
    INFO("Omega = " << Omega);
    REQUIRE((rows.size() == 1 || rows.size() == 3));
    if (rows.size() == 1) {
      CHECK(t.column("stable")[rows[0]] == 1);
      ++one;
      continue;
    }
    ++three;
    CHECK(t.column("stable")[rows[0]] == 1);  // lower branch
    CHECK(t.column("stable")[rows[1]] == 0);  // middle, between the folds: a saddle
    CHECK(t.column("floquet_max")[rows[1]] > 1.0);
    CHECK(t.column("stable")[rows[2]] == 1);  // upper branch
    CHECK(t.column("Z_m")[rows[0]] < t.column("Z_m")[rows[1]]);
    CHECK(t.column("Z_m")[rows[1]] < t.column("Z_m")[rows[2]]);
  }
  CHECK(one >= 3);    // below the fold the response is single-valued
  CHECK(three >= 5);  // the fold opens at Omega ~ 1.2 and is still open at 1.8
  // time integration from the first-harmonic start settles on one of the stable HB orbits
  const Run time = run("nlh-sweep", duffing + "--Omega 1.5 --method time:exact");
  REQUIRE(time.code == 0);
  const double Z_time = table_of(time.out).column("Z_m")[0];
  const std::vector<std::size_t> at_1_5 = rows_where(t, "Omega", 1.5);
  REQUIRE(at_1_5.size() == 3);
  const double lower = t.column("Z_m")[at_1_5[0]], upper = t.column("Z_m")[at_1_5[2]];
  CHECK((std::abs(Z_time - lower) < 0.01 * lower || std::abs(Z_time - upper) < 0.01 * upper));
}

TEST_CASE("nlh-sweep HB of a bistable harvester: intra-well and cross-well orbits with their stability") {
  using namespace nlh::app;
  ModelFlags f;
  f.mass = 1.0, f.stiffness = -10.0, f.k3 = 10.0, f.c1 = 0.5, f.fs = 0.2;
  const SweepOscillator base = make_oscillator(f);
  auto time_orbit = [&](double Y, double z0, bool attractor_only) {  // exact stick-slip time integration
    nlh::SteadyStateOptions o;
    if (z0 != 0.0) o.start = nlh::SteadyStateOptions::Start::given, o.z0 = z0;
    o.attractor_only = attractor_only;
    return nlh::steady_state(at(base, 4.0, Y), o);
  };
  const std::string at_4_rad_s = "--frequency-hz 0.636619772 --method hb:H=5";
  SECTION("a gentle drive: one stable orbit in each well, the unstable orbit about the saddle") {
    const Run r = run("nlh-sweep", bistable + "--Y 0.05 " + at_4_rad_s);
    INFO(r.err);
    REQUIRE(r.code == 0);
    const nlh::Table t = table_of(r.out);
    REQUIRE(t.rows() == 3);  // ordered by centre: left well, saddle, right well
    const auto& z_mean = t.column("z_mean_m");
    const auto& Z = t.column("Z_m");
    CHECK(t.column("stable") == std::vector<double>{1, 0, 1});
    CHECK(z_mean[2] == Approx(-z_mean[0]).epsilon(1e-6));  // mirror images
    CHECK(Z[2] == Approx(Z[0]).epsilon(1e-6));
    CHECK(std::abs(z_mean[1]) < 1e-9);
    const nlh::SteadyState right = time_orbit(0.05, 1.0, true);
    CHECK(right.stable);
    CHECK(Z[2] == Approx(right.Z).epsilon(0.01));
    CHECK(z_mean[2] == Approx(right.z_mean).epsilon(0.01));
    WARN("bistable, Y = 0.05 m: intra-well HB Z = " << Z[2] << " m about " << z_mean[2] << " m, time " << right.Z
                                                    << " m about " << right.z_mean << " m");
  }
  SECTION("a strong drive: the stable cross-well orbit and the saddle orbit") {
    const Run r = run("nlh-sweep", bistable + "--Y 0.5 " + at_4_rad_s);
    INFO(r.err);
    REQUIRE(r.code == 0);
    const nlh::Table t = table_of(r.out);
    const nlh::SteadyState cross = time_orbit(0.5, 0.0, true);
    const nlh::SteadyState saddle = time_orbit(0.5, 0.0, false);  // shooting from the first-harmonic start
    REQUIRE(!saddle.stable);
    int cross_found = 0, saddle_found = 0;
    for (std::size_t i = 0; i < t.rows(); ++i) {
      const double Z = t.column("Z_m")[i];
      if (std::abs(Z - cross.Z) < 0.005 * cross.Z) {
        ++cross_found;
        CHECK(t.column("stable")[i] == 1);
        CHECK(std::abs(t.column("z_mean_m")[i]) < 1e-9);
      }
      if (std::abs(Z - saddle.Z) < 0.005 * saddle.Z) {
        ++saddle_found;
        CHECK(t.column("stable")[i] == 0);
        CHECK(t.column("floquet_max")[i] == Approx(saddle.floquet_max).epsilon(0.02));
      }
    }
    CHECK(cross_found == 1);
    CHECK(saddle_found == 1);
    WARN("bistable, Y = 0.5 m: time integration cross-well Z = " << cross.Z << " m, saddle orbit Z = " << saddle.Z
                                                                 << " m (max |mu| " << saddle.floquet_max << ")\n"
                                                                 << r.out);
  }
  SECTION("first-harmonic balance with the constant term finds the same orbits") {
    const Run r = run("nlh-level", bistable + "--Y 0.05 --frequency-hz 0.636619772 --method hb");
    REQUIRE(r.code == 0);
    const nlh::Table t = table_of(r.out);
    REQUIRE(t.rows() == 3);
    CHECK(t.column("stable") == std::vector<double>{1, 0, 1});
    CHECK(t.column("z_mean_m")[2] == Approx(0.98).epsilon(0.02));
  }
}
