// Bad input, table-driven: every case feeds one bad parameter, file or flag to
// the library or to an app (run as a real process from $NLH_BIN) and asserts
// the outcome: the library throws InvalidParameter / InputError naming the
// parameter or file:line: column; an app exits with the documented code,
// prints ONE line on stderr naming the flag or file, and writes nothing.
// Also here, with real processes: output to a missing folder, kill -9 in the
// middle of a sweep (the previous file survives, no partial file appears), and
// identical output files for one and two threads.
#include <catch2/catch.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlharvest/harmonic_balance.hpp>
#include <nlharvest/identify/record.hpp>
#include <nlharvest/simulate.hpp>
#include <nlharvest/table.hpp>

namespace fs = std::filesystem;
using namespace nlh;

namespace {

constexpr double nan_ = std::numeric_limits<double>::quiet_NaN();
constexpr double inf_ = std::numeric_limits<double>::infinity();

fs::path scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("nlh_bad_input_" + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}
std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
void write(const fs::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}
std::vector<std::string> files_in(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

// ---------------------------------------------------------------- processes
std::string app_path(const std::string& app) {
  const char* dir = std::getenv("NLH_BIN");
  return (dir ? std::string(dir) : std::string(NLH_BINARY_DIR) + "/apps") + "/" + app;
}

struct Outcome {
  int code = -1;    // exit code, -1 if killed by a signal
  int signal = 0;   // the signal that ended it, 0 if it exited
  std::string out, err;
};

/// Runs `app args...` with stdout/stderr captured; if kill_after_s > 0 sends SIGKILL then.
Outcome run_app(const std::string& app, const std::vector<std::string>& args, double kill_after_s = 0) {
  const fs::path d = scratch("proc_" + app);
  const fs::path out = d / "stdout", err = d / "stderr";
  const std::string exe = app_path(app);
  std::vector<std::string> argv_s{exe};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(o, 1);
    ::dup2(e, 2);
    ::execv(exe.c_str(), argv.data());
    ::_exit(127);
  }
  int status = 0;
  if (kill_after_s > 0) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(kill_after_s);
    while (::waitpid(pid, &status, WNOHANG) == 0) {
      if (std::chrono::steady_clock::now() >= deadline) {
        ::kill(pid, SIGKILL);
        ::waitpid(pid, &status, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  } else {
    ::waitpid(pid, &status, 0);
  }
  Outcome r;
  if (WIFEXITED(status)) r.code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) r.signal = WTERMSIG(status);
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

std::vector<std::string> split_args(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> v;
  for (std::string a; in >> a;) v.push_back(a);
  return v;
}

bool has_nan_text(const std::string& s) {
  std::string lower(s);
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return lower.find("nan") != std::string::npos || lower.find("inf") != std::string::npos;
}

// ---------------------------------------------------------------- library cases
/// Runs `call`, returns the message of the InvalidParameter / InputError it throws ("" if none).
std::string message_of(const std::function<void()>& call) {
  try {
    call();
  } catch (const InvalidParameter& e) {
    return std::string("InvalidParameter: ") + e.what();
  } catch (const InputError& e) {
    return std::string("InputError: ") + e.what();
  }
  return "";
}

struct ApiCase {
  const char* what;
  std::function<void()> call;
  std::string must_contain;  // the parameter, or file:line: column
};

using SmoothOsc = Oscillator<Forces<LinearViscous, CubicViscous>, Forces<LinearSpring, CubicSpring>>;
SmoothOsc smooth(double m = 1, double c1 = 0.1, double c3 = 0, double k = 39.48, double k3 = 0, HarmonicBase e = {0.01, 6.0, 0.0},
                 double M = nan_) {
  return SmoothOsc(m, Forces(LinearViscous{c1}, CubicViscous{c3}), Forces(LinearSpring{k}, CubicSpring{k3}), e, M);
}
template <class D, class S>
void build(D d, S s, HarmonicBase e = {0.01, 6.0, 0.0}) {
  Oscillator<D, S> osc(1.0, std::move(d), std::move(s), e);
}

}  // namespace

TEST_CASE("library API: every bad parameter throws InvalidParameter naming it") {
  const std::vector<double> t3{0, 1, 2};
  const ApiCase cases[] = {
      {"mass zero", [] { smooth(0.0); }, "'mass'"},
      {"mass negative", [] { smooth(-1.0); }, "'mass'"},
      {"mass NaN", [] { smooth(nan_); }, "'mass'"},
      {"effective mass infinite", [] { smooth(1, 0.1, 0, 39.48, 0, {0.01, 6, 0}, inf_); }, "'effective_mass'"},
      {"effective mass negative", [] { smooth(1, 0.1, 0, 39.48, 0, {0.01, 6, 0}, -2.0); }, "'effective_mass'"},
      {"negative linear damping", [] { smooth(1, -0.1); }, "'linear_damping.c1'"},
      {"infinite cubic damping", [] { smooth(1, 0.1, inf_); }, "'cubic_damping.c3'"},
      {"infinite stiffness", [] { smooth(1, 0.1, 0, inf_); }, "'linear_stiffness.k'"},
      {"NaN cubic stiffness", [] { smooth(1, 0.1, 0, 39.48, nan_); }, "'cubic_stiffness.k3'"},
      {"negative Coulomb friction", [] { build(CoulombFriction{-1.0}, LinearSpring{1.0}); }, "'coulomb_friction.fs'"},
      {"Stribeck velocity scale zero", [] { build(StribeckFriction{1.0, 0.5, 0.0}, LinearSpring{1.0}); },
       "'stribeck_friction.vs'"},
      {"negative quadratic damping", [] { build(QuadraticViscous{-1.0}, LinearSpring{1.0}); }, "'quadratic_damping.c2'"},
      {"end-stop gap zero", [] { build(LinearViscous{0.1}, EndStops{1e4, 0.0}); }, "'end_stops.gap'"},
      {"NaN force offset", [] { build(ForceOffset{nan_}, LinearSpring{1.0}); }, "'force_offset.f0'"},
      {"drive frequency zero", [] { smooth(1, 0.1, 0, 39.48, 0, {0.01, 0.0, 0.0}); }, "'omega'"},
      {"negative base amplitude", [] { smooth(1, 0.1, 0, 39.48, 0, {-0.01, 6.0, 0.0}); }, "'Y'"},
      {"infinite drive phase", [] { smooth(1, 0.1, 0, 39.48, 0, {0.01, 6.0, inf_}); }, "'phi'"},
      {"tanh eps zero", [] { FrictionTreatment::tanh(0.0); }, "'eps'"},
      {"tolerance zero",
       [] {
         IntegrationOptions o;
         o.rtol = 0.0;
         simulate(smooth(), {0.0, 1.0}, 0.0, 0.0, o);
       },
       "'rtol'"},
      {"negative max step",
       [] {
         IntegrationOptions o;
         o.max_step = -1.0;
         simulate(smooth(), {0.0, 1.0}, 0.0, 0.0, o);
       },
       "'max_step'"},
      {"steady state max_periods 1",
       [] {
         SteadyStateOptions o;
         o.max_periods = 1;
         steady_state(smooth(), o);
       },
       "'max_periods'"},
      {"steady state settle_tol NaN",
       [] {
         SteadyStateOptions o;
         o.settle_tol = nan_;
         steady_state(smooth(), o);
       },
       "'settle_tol'"},
      {"sampled signal time not increasing", [t3] { SampledSignal({0, 1, 1}, {0, 1, 2}, "a_base"); },
       "a_base: time does not increase at sample 2"},
      {"sampled signal NaN value", [t3] { SampledSignal(t3, {0, nan_, 2}, "a_base"); }, "a_base: sample 1 is not finite"},
      {"sampled signal lengths differ", [t3] { SampledSignal(t3, {0, 1}, "force"); }, "force: time and value arrays"},
      {"first harmonic negative drive", [] { solve_first_harmonic(LinearSpring{1.0}, 1.0, 1.0, -1.0); },
       "'drive amplitude'"},
      {"first harmonic zero frequency", [] { solve_first_harmonic(LinearSpring{1.0}, 1.0, 0.0, 1.0); }, "'omega'"},
  };
  int tried = 0;
  for (const ApiCase& c : cases) {
    const std::string m = message_of(c.call);
    INFO(c.what << " -> " << (m.empty() ? "(no error)" : m));
    CHECK_THAT(m, Catch::StartsWith("InvalidParameter") || Catch::StartsWith("InputError"));
    CHECK_THAT(m, Catch::Contains(c.must_contain));
    ++tried;
  }
  CHECK(tried == int(std::size(cases)));
}

TEST_CASE("record files: every defect is reported as file:line: column") {
  const fs::path d = scratch("records");
  struct FileCase {
    const char* what;
    std::string text;
    std::string must_contain;  // after the path
  };
  const std::string meta = "# sample_rate_hz: 1\n";
  const FileCase cases[] = {
      {"empty file", "", ": no header row"},
      {"comments and blank lines only", "# nothing\n\n# here\n", ": no header row"},
      {"header only", "t,z,a_base\n", ": header only, no data rows"},
      {"missing column z", "t,y\n0,1\n1,2\n2,3\n", ": missing required column 'z'"},
      {"missing column t", "z,force\n0,1\n1,2\n2,3\n", ": missing required column 't'"},
      {"no excitation column", "t,z\n0,1\n1,2\n2,3\n", ": no excitation column"},
      {"duplicated column", "t,z,z\n0,1,2\n1,2,3\n2,3,4\n", ":1: column 3: duplicated column 'z'"},
      {"empty column name", "t,,z\n0,1,2\n", ":1: column 2: empty column name"},
      {"non-numeric cell", "t,z,a_base\n0,1,2\n1,x,2\n2,3,3\n", ":3: column 2: 'x' in column 'z' is not a number"},
      {"number with trailing junk", "t,z,a_base\n0,1,2\n1,2,3\n2,3,4m\n", ":4: column 3: '4m'"},
      {"empty cell", "t,z,a_base\n0,1,2\n1,,3\n2,3,4\n", ":3: column 2"},
      {"NaN cell", "t,z,a_base\n0,1,2\n1,nan,3\n2,3,4\n", ":3: column 2: non-finite"},
      {"infinite cell", "t,z,force\n0,1,2\n1,2,-inf\n2,3,4\n", ":3: column 3: non-finite"},
      {"too few cells", "t,z,a_base\n0,1,2\n1,2\n2,3,4\n", ":3: expected 3 cells, found 2"},
      {"too many cells after blank lines", "t,z,a_base\n\n0,1,2\n\n1,2,3,4\n", ":5: expected 3 cells, found 4"},
      {"time not increasing", "t,z,a_base\n0,1,2\n2,1,2\n1,3,3\n", ":4: column 1: time does not increase"},
      {"time repeated", "z,t,a_base\n0,0,2\n1,1,2\n1,1,3\n", ":4: column 2: time does not increase"},
      {"irregular sampling", "t,z,a_base\n0,0,0\n1,0,0\n2,0,0\n3.5,0,0\n4.5,0,0\n", ":5: column 1: irregular sampling"},
      {"only two samples", "t,z,a_base\n0,0,0\n1,0,0\n", ":3: only 2 sample(s)"},
      {"sample rate metadata disagrees", "# sample_rate_hz: 50\nt,z,a_base\n0,0,0\n1,0,0\n2,0,0\n", ": metadata sample_rate_hz"},
      {"metadata not a number", meta + "# nominal_frequency_hz: fast\nt,z,a_base\n0,0,0\n1,0,0\n2,0,0\n",
       ": metadata 'nominal_frequency_hz' is not a finite number"},
      {"metadata mass negative", meta + "# mass_kg: -2\nt,z,a_base\n0,0,0\n1,0,0\n2,0,0\n", ": metadata mass_kg must be > 0"},
      {"metadata mass NaN", meta + "# mass_kg: nan\nt,z,a_base\n0,0,0\n1,0,0\n2,0,0\n", ": metadata 'mass_kg'"},
      {"y whose second difference overflows", "t,z,y\n0,0,1e308\n1,0,-1e308\n2,0,1e308\n3,0,-1e308\n",
       ":2: column 3: the base acceleration from 'y' overflows"},
      {"denormal time steps", "t,z,a_base\n0,0,0\n1e-320,0,1\n2e-320,0,0\n3e-320,0,1\n", ":3: column 1: time step"},
  };
  int tried = 0;
  for (const FileCase& c : cases) {
    const fs::path p = d / (std::string("case_") + std::to_string(tried++) + ".csv");
    write(p, c.text);
    const std::string m = message_of([&] { read_record(p.string()); });
    INFO(c.what << " -> " << (m.empty() ? "(no error)" : m));
    CHECK_THAT(m, Catch::StartsWith("InputError: " + p.string() + c.must_contain));
  }
  CHECK(tried == int(std::size(cases)));
}

TEST_CASE("record paths and data sets: missing, empty and mixed") {
  const fs::path d = scratch("datasets");
  const fs::path empty = d / "empty";
  fs::create_directories(empty);
  write(empty / "notes.txt", "t,z,a_base\n0,0,0\n1,0,0\n2,0,0\n");  // not a *.csv: not a record
  CHECK_THAT(message_of([&] { read_table((d / "absent.csv").string()); }),
             Catch::Contains((d / "absent.csv").string() + ": cannot open"));
  CHECK_THAT(message_of([&] { read_records({(d / "absent").string()}); }),
             Catch::Contains((d / "absent").string() + ": no such file or folder"));
  CHECK_THAT(message_of([&] { read_records({empty.string()}); }),
             Catch::Contains(empty.string() + ": folder holds no records"));
  CHECK_THAT(message_of([&] { read_records({}); }), Catch::Contains("no records given"));
  const fs::path mixed = d / "mixed";
  fs::create_directories(mixed);
  write(mixed / "a.csv", "t,z,a_base\n0,0,0\n1,0,0\n2,0,0\n");
  write(mixed / "b.csv", "t,z,force\n0,0,0\n1,0,0\n2,0,0\n");
  CHECK_THAT(message_of([&] { read_records({mixed.string()}); }),
             Catch::Contains((mixed / "b.csv").string() + ": is force-driven"));
  write(mixed / "b.csv", "t,z,a_base\n0,0,0\n0.5,0,0\n1,0,0\n");
  CHECK_THAT(message_of([&] { read_records({mixed.string()}); }),
             Catch::Contains((mixed / "b.csv").string() + ": sampled at 2.0"));
}

TEST_CASE("record files: comments, blank lines, CRLF and spaces are accepted") {
  std::istringstream in("# sample_rate_hz: 2\n\n t , z , a_base \r\n\n0,1,2\r\n0.5 , 2 , 3\n\n1,3,4\r\n");
  const Record r = record_from_table(parse_table(in, "ok.csv"));
  CHECK(r.size() == 3);
  CHECK(r.sample_rate_hz == 2.0);
  CHECK(r.z == std::vector<double>{1, 2, 3});
}

// ---------------------------------------------------------------- app cases
namespace {
struct AppCase {
  const char* app;
  std::string args;
  int code;                  // expected exit code
  std::string must_contain;  // in the one stderr line
};
const std::string sweep_model = "--mass 1 --stiffness 39.4784176 --c1 1.343 --fs 1 ";
}  // namespace

TEST_CASE("apps: bad flags and values exit non-zero with one stderr line naming them") {
  const fs::path d = scratch("app_cases");
  const std::string rig_out = (d / "rig").string();
  const std::string no_folder = (d / "no" / "such" / "folder" / "out.csv").string();
  write(d / "a_file", "x");
  // nlh-identify inputs: one good force-driven record, a bad one, an empty folder, bad reports
  const fs::path recs = d / "recs", empty = d / "empty";
  fs::create_directories(recs);
  fs::create_directories(empty);
  {
    std::ostringstream r;
    r << "# sample_rate_hz: 100\nt,z,force\n";
    for (int i = 0; i < 200; ++i) r << i / 100.0 << "," << 0.01 * std::sin(6.28 * i / 100.0) << "," << std::cos(6.28 * i / 100.0) << "\n";
    write(recs / "r.csv", r.str());
  }
  const std::string bad_cell = (d / "bad_cell.csv").string();
  write(bad_cell, "t,z,force\n0,1,2\n1,x,3\n2,3,4\n");
  const std::string v99 = (d / "v99.json").string(), not_json = (d / "bad.json").string(),
                    other = (d / "other.json").string();
  write(v99, R"({"schema": "nlharvest.identify.report", "version": 99})");
  write(not_json, "nope");
  write(d / "tr.csv", "f_hz,Y_m,Z_m\n1,0.01,0.02\n2,abc,0.1\n");
  write(other, "[1, 2]");
  const std::string id = "--no-plots --out " + (d / "id_out").string() + " --data ";
  const AppCase cases[] = {
      // nlh-virtual-rig
      {"nlh-virtual-rig", "--out " + rig_out + " --frobnicate 3", 2, "--frobnicate"},
      {"nlh-virtual-rig", "--mass 2", 2, "--out"},
      {"nlh-virtual-rig", "--out " + rig_out + " --mass -1", 2, "'--mass'"},
      {"nlh-virtual-rig", "--out " + rig_out + " --mass nan", 2, "--mass"},
      {"nlh-virtual-rig", "--out " + rig_out + " --mass abc", 2, "--mass"},
      {"nlh-virtual-rig", "--out " + rig_out + " --c1 -0.5", 2, "'linear_damping.c1'"},
      {"nlh-virtual-rig", "--out " + rig_out + " --k3 inf", 2, "k3"},
      {"nlh-virtual-rig", "--out " + rig_out + " --frequencies-hz 5:1:3", 2, "--frequencies-hz: empty range"},
      {"nlh-virtual-rig", "--out " + rig_out + " --frequencies-hz 1,abc", 2, "--frequencies-hz: 'abc'"},
      {"nlh-virtual-rig", "--out " + rig_out + " --frequencies-hz 1:2", 2, "--frequencies-hz: expected MIN:MAX:COUNT"},
      {"nlh-virtual-rig", "--out " + rig_out + " --amplitudes 0.01:0.02:0", 2, "--amplitudes: COUNT"},
      {"nlh-virtual-rig", "--out " + rig_out + " --drive sideways", 2, "--drive"},
      {"nlh-virtual-rig", "--out " + rig_out + " --stribeck 1", 2, "--stribeck: expected two"},
      {"nlh-virtual-rig", "--out " + rig_out + " --end-stops 1e4,0", 2, "'end_stops.gap'"},
      {"nlh-virtual-rig", "--out " + rig_out + " --sample-rate 0", 2, "sample_rate_hz"},
      {"nlh-virtual-rig", "--out " + rig_out + " --duration -1", 2, "duration_s"},
      {"nlh-virtual-rig", "--out " + (d / "a_file" / "sub").string() + " --duration 1", 2,
       (d / "a_file" / "sub").string()},
      // nlh-virtual-rig: excitation kinds and the asymmetric laws
      {"nlh-virtual-rig", "--out " + rig_out + " --excitation sawtooth", 2, "--excitation"},
      {"nlh-virtual-rig", "--out " + rig_out + " --excitation multisine --amplitude 1e-3", 2, "--band-hz: required"},
      {"nlh-virtual-rig", "--out " + rig_out + " --excitation random --band-hz 2,10", 2, "--amplitude: required"},
      {"nlh-virtual-rig", "--out " + rig_out + " --excitation chirp --band-hz 10,2 --amplitude 1e-3", 2,
       "--band-hz: expected 0 < FMIN < FMAX"},
      {"nlh-virtual-rig", "--out " + rig_out + " --excitation chirp --band-hz 2 --amplitude 1e-3", 2,
       "--band-hz: expected two"},
      {"nlh-virtual-rig", "--out " + rig_out + " --excitation multisine --band-hz 2,abc --amplitude 1e-3", 2,
       "--band-hz: 'abc'"},
      {"nlh-virtual-rig", "--out " + rig_out + " --excitation random --band-hz 2,10 --amplitude -1", 2, "'--amplitude'"},
      {"nlh-virtual-rig", "--out " + rig_out + " --excitation random --band-hz 2,600 --amplitude 1 --sample-rate 1000", 2,
       "below half the sample_rate_hz"},
      {"nlh-virtual-rig", "--out " + rig_out + " --excitation multisine --band-hz 2.01,2.02 --amplitude 1 --duration 10",
       2, "no frequency line"},
      {"nlh-virtual-rig", "--out " + rig_out + " --excitation multisine --band-hz 2,10 --amplitude 1 --ramp 40", 2,
       "ramp_s"},
      {"nlh-virtual-rig", "--out " + rig_out + " --excitation random --band-hz 2,10 --amplitude 1 --records 0", 2,
       "--records"},
      {"nlh-virtual-rig", "--out " + rig_out + " --excitation random --band-hz 2,10 --amplitude 1 --records 2.5", 2,
       "--records"},
      {"nlh-virtual-rig", "--out " + rig_out + " --excitation chirp --band-hz 2,10 --amplitude 1 --frequencies-hz 3", 2,
       "--frequencies-hz: not used with --excitation chirp"},
      {"nlh-virtual-rig", "--out " + rig_out + " --band-hz 2,10", 2, "--band-hz: not used with --excitation stepped-sine"},
      {"nlh-virtual-rig", "--out " + rig_out + " --excitation multisine --band-hz 2,10 --amplitude 1 --kp 3", 2,
       "--kp: not used"},
      {"nlh-virtual-rig", "--out " + rig_out + " --excitation closed-loop --band-hz 1,5 --amplitude 1e-3 --kp 1e4", 2,
       "--kd: required"},
      {"nlh-virtual-rig", "--out " + rig_out + " --excitation closed-loop --band-hz 1,5 --amplitude 1e-3 --kp 1e4 --kd -3",
       2, "'--kd'"},
      {"nlh-virtual-rig",
       "--out " + rig_out + " --excitation closed-loop --band-hz 1,5 --amplitude 1e-3 --kp 1e4 --kd 30 --drive base", 2,
       "--drive: a closed-loop record is force-driven"},
      {"nlh-virtual-rig", "--out " + rig_out + " --excitation free-decay --amplitude 0", 2, "release displacement"},
      {"nlh-virtual-rig", "--out " + rig_out + " --excitation free-decay --amplitude 0.01 --band-hz 1,2", 2,
       "--band-hz: not used with --excitation free-decay"},
      {"nlh-virtual-rig", "--out " + rig_out + " --c-asym nan", 2, "'asymmetric_damping.c_a'"},
      {"nlh-virtual-rig", "--out " + rig_out + " --k2 inf", 2, "'asymmetric_stiffness.k2'"},
      // nlh-sweep
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 1 --bogus", 2, "--bogus"},
      {"nlh-sweep", sweep_model + "--Omega 1", 2, "--Y"},
      {"nlh-sweep", "--mass 1 --stiffness 0 --Y 0.1 --Omega 1", 2, "--stiffness"},
      {"nlh-sweep", "--mass 1 --stiffness inf --Y 0.1 --Omega 1", 2, "--stiffness"},
      {"nlh-sweep", "--mass 1 --stiffness 39 --c3 -1 --Y 0.1 --Omega 1", 2, "--c3"},
      {"nlh-sweep", "--mass 1 --stiffness 39 --k3 nan --Y 0.1 --Omega 1", 2, "--k3"},
      {"nlh-sweep", sweep_model + "--Y inf --Omega 1", 2, "--Y"},
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 0.5:2:", 2, "--Omega: COUNT"},
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 0.5:2:1e3", 2, "--Omega: COUNT"},
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 0.5:2:100000000", 2, "--Omega: COUNT"},
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 0.5:2:1", 2, "--Omega: COUNT 1 gives MIN only"},
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omgea 1", 2, "unknown flag '--Omgea' (did you mean --Omega?)"},
      {"nlh-sweep", sweep_model + "--Y --Omega 1", 2, "--Y has no value (it took the flag '--Omega' as its value)"},
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 1 --method newton", 2, "--method: unknown method 'newton'"},
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 1 --method time:tanh=", 2, "--method"},
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 1 --threads 0", 2, "--threads"},
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 1 --threads -3", 2, "--threads"},
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 1 --shard 0/2", 2, "--shard"},
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 1 --shard two", 2, "--shard"},
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 1 --method time:exact --rtol 0", 2, "--rtol"},
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 1 --method time:exact --settle-tol -1", 2, "--settle-tol"},
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 1 --out " + no_folder, 2, no_folder},
      // --law NAME.PARAM=VALUE (nlh-sweep, nlh-level, nlh-virtual-rig)
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 1 --law coulomb_fricton.fs=1", 2,
       "--law coulomb_fricton.fs=1: unknown law 'coulomb_fricton' (did you mean coulomb_friction?)"},
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 1 --law end_stops.gapp=0.1", 2,
       "end_stops has no parameter 'gapp' (did you mean gap?); its parameters: kc, gap"},
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 1 --law end_stops.gap=0", 2,
       "--law end_stops.gap=0: must be > 0, got 0"},
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 1 --law end_stops.kc=1e4x", 2, "--law end_stops.kc=1e4x: '1e4x' is not a finite number"},
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 1 --law end_stops", 2, "--law: expected NAME.PARAM=VALUE"},
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 1 --law coulomb_friction.fs=2", 2,
       "--law coulomb_friction.fs=2: coulomb_friction.fs is set twice"},
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 1 --law force_offset.f0=1 --law force_offset.f0=2", 2,
       "force_offset.f0 is set twice"},
      {"nlh-sweep", sweep_model + "--Y 0.1 --Omega 1 --law dahl_friction.fc=1", 2,
       "--law dahl_friction.fc=1: dahl_friction has internal states"},
      {"nlh-level", sweep_model + "--Omega 1 --Y 0.1 --law quadratic_damping.c2=-1", 2,
       "--law quadratic_damping.c2=-1: must be >= 0, got -1"},
      {"nlh-virtual-rig", "--out " + rig_out + " --law lugre_friction.z_ps=-1", 2,
       "--law lugre_friction.z_ps=-1: must be > 0, got -1"},
      {"nlh-virtual-rig", "--out " + rig_out + " --law maxwel_slip_friction.fc=1", 2,
       "unknown law 'maxwel_slip_friction' (did you mean maxwell_slip_friction?)"},
      {"nlh-virtual-rig", "--out " + rig_out + " --end-stops 1e4,0.01 --law end_stops.gap=0.02", 2,
       "end_stops.gap is set twice"},
      // nlh-level
      {"nlh-level", sweep_model + "--Omega 1 --Y 0.2:0.1:3", 2, "--Y: empty range"},
      {"nlh-level", sweep_model + "--Omega -1 --Y 0.1", 2, "--Omega"},
      {"nlh-level", sweep_model + "--Omega 1 --Y 0.1 --c1-role stored", 2, "--c1-role"},
      {"nlh-level", "--mass 1 --stiffness 39 --effective-mass -1 --Omega 1 --Y 0.1", 2, "--effective-mass"},
      {"nlh-level", "--mass 1 --stiffness 39 --effective-mass nan --Omega 1 --Y 0.1", 2, "--effective-mass"},
      // nlh-identify
      {"nlh-identify", id + (d / "nothere").string(), 2, (d / "nothere").string() + ": no such file or folder"},
      {"nlh-identify", id + empty.string(), 2, empty.string() + ": folder holds no records"},
      {"nlh-identify", id + bad_cell, 2, bad_cell + ":3: column 2: 'x'"},
      {"nlh-identify", id + recs.string() + " --model bogus_law", 2, "--model: unknown law 'bogus_law'"},
      {"nlh-identify", id + recs.string() + " --model ,", 2, "--model"},
      {"nlh-identify", id + recs.string() + " --controller 1,2", 2, "--controller"},
      {"nlh-identify", id + recs.string() + " --controller 1,-2,3", 2, "--controller"},
      {"nlh-identify", id + recs.string() + " --mass-kg -1", 2, "--mass-kg"},
      {"nlh-identify", id + recs.string() + " --mass-kg 0", 2, "--mass-kg: must be a positive number, got '0'"},
      {"nlh-identify", id + recs.string() + " --threads 0", 2, "--threads"},
      {"nlh-identify", "--no-plots --data " + recs.string(), 2, "--out"},
      {"nlh-identify", id + recs.string() + " --validate " + (d / "none.json").string(), 2, "none.json: cannot open"},
      {"nlh-identify", id + recs.string() + " --validate " + not_json, 2, not_json + ": not valid JSON"},
      {"nlh-identify", id + recs.string() + " --validate " + other, 2, other + ": not an nlh-identify report"},
      {"nlh-identify", id + recs.string() + " --validate " + v99, 2, v99 + ": report version 99"},
      // nlh-paper
      {"nlh-paper", "--out " + (d / "paper").string() + " --frequency-points 0", 2, "--frequency-points"},
      {"nlh-paper", "--out " + (d / "paper").string() + " --harmonics -1", 2, "--harmonics"},
      {"nlh-paper", "--out " + (d / "paper").string() + " --threads 0", 2, "--threads"},
      {"nlh-paper", "--out " + (d / "paper").string() + " --only fig9", 2, "--only"},
      {"nlh-paper", "--out " + (d / "a_file" / "x").string() + " --frequency-points 3 --level-points 3", 2,
       (d / "a_file" / "x").string() + ": cannot create output folder"},
      // nlh-rig
      {"nlh-rig", "--out " + (d / "rig_out").string() + " --fit-transmissibility " + (d / "none.csv").string(), 2,
       (d / "none.csv").string() + ": cannot open"},
      {"nlh-rig", "--out " + (d / "rig_out").string() + " --fit-transmissibility " + (d / "tr.csv").string(), 2,
       (d / "tr.csv").string() + ":3: column 2: 'abc' in column 'Y_m'"},
      {"nlh-rig", "--out " + (d / "rig_out").string() + " --Rl -5", 2, "--Rl"},
      {"nlh-rig", "--out " + (d / "rig_out").string() + " --m nan", 2, "--m"},
      {"nlh-rig", "--out " + (d / "rig_out").string() + " --fit-fs", 2, "--fit-fs"},
      // no bounded response: undamped at resonance (HB and time integration alike)
      {"nlh-sweep", "--mass 1 --stiffness 39 --Y 0.1 --Omega 1", 3, "no bounded amplitude"},
      {"nlh-sweep", "--mass 1 --stiffness 39 --Y 0.1 --Omega 1 --method time:exact", 3, "no bounded amplitude"},
      {"nlh-level", "--mass 1 --stiffness 39 --fs 0.01 --Y 0.1 --Omega 1", 3, "no bounded amplitude"},
  };
  int tried = 0;
  for (const AppCase& c : cases) {
    const Outcome r = run_app(c.app, split_args(c.args));
    INFO(c.app << " " << c.args << "\n  exit " << r.code << " signal " << r.signal << "\n  stderr: " << r.err
               << "  stdout: " << r.out);
    CHECK(r.signal == 0);
    CHECK(r.code == c.code);
    CHECK_THAT(r.err, Catch::Contains(c.must_contain));
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK(r.out.empty());
    ++tried;
  }
  CHECK(tried == int(std::size(cases)));
  CHECK_FALSE(fs::exists(rig_out));                 // nothing written by a refused run
  CHECK_FALSE(fs::exists(d / "id_out"));
  CHECK_FALSE(fs::exists(d / "paper"));
  CHECK_FALSE(fs::exists(d / "no"));                // and no folder made for a refused output
}

// ---------------------------------------------------------------- output files
TEST_CASE("nlh-sweep: kill -9 mid-sweep leaves the previous file intact and no partial file") {
  const fs::path d = scratch("kill");
  const fs::path csv = d / "sweep.csv";
  const std::string sweep = sweep_model + "--Y 0.1 --Omega 0.2:3:1000 --method time:exact --threads 2 --out " + csv.string();
  // The kill comes a quarter of the way through the time the same sweep took to finish, so it
  // lands mid-sweep however fast the machine and the integrator are (with room for load changes).
  const auto start = std::chrono::steady_clock::now();
  REQUIRE(run_app("nlh-sweep", split_args(sweep)).code == 0);
  const double full_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  write(csv, "previous complete result\n");
  const Outcome killed = run_app("nlh-sweep", split_args(sweep), full_s / 4);
  REQUIRE(killed.signal == SIGKILL);
  CHECK(slurp(csv) == "previous complete result\n");
  CHECK(files_in(d) == std::vector<std::string>{"sweep.csv"});
  // A run that finishes replaces it with a complete table.
  const Outcome done = run_app("nlh-sweep", split_args(sweep_model + "--Y 0.1 --Omega 0.5:1.5:3 --out " + csv.string()));
  REQUIRE(done.code == 0);
  CHECK(read_table(csv.string()).rows() == 3);
  CHECK(files_in(d) == std::vector<std::string>{"sweep.csv"});
}

TEST_CASE("nlh-virtual-rig: a refused or interrupted run never leaves an incomplete record") {
  const fs::path d = scratch("rig_kill");
  const fs::path out = d / "records";
  const std::string plan = "--out " + out.string() + " --stiffness 39.48 --c1 0.5 --fs 0.2 --duration 4 --sample-rate 500 ";
  const Outcome first = run_app("nlh-virtual-rig", split_args(plan + "--frequencies-hz 0.5:1.5:3"));
  REQUIRE(first.code == 0);
  const std::vector<std::string> written = files_in(out);
  REQUIRE(written.size() == 3);
  // Killed at staggered moments while re-writing the set: every *.csv present must still read as a full record.
  for (double after : {0.05, 0.2, 0.4}) {
    run_app("nlh-virtual-rig", split_args(plan + "--frequencies-hz 0.5:1.5:3 --seed 7"), after);
    for (const auto& e : fs::directory_iterator(out)) {
      if (e.path().extension() != ".csv") continue;
      INFO(e.path() << " after a kill at " << after << " s");
      CHECK(read_record(e.path().string()).size() == 2001);  // 4 s at 500 Hz, both ends
    }
  }
  // A refused run (bad flag after the good ones) leaves the folder as it was.
  const std::string before = slurp(out / written.front());
  const Outcome refused = run_app("nlh-virtual-rig", split_args(plan + "--frequencies-hz 0.5:1.5:3 --distortion -1"));
  CHECK(refused.code == 2);
  CHECK(slurp(out / written.front()) == before);
}

// ---------------------------------------------------------------- determinism
TEST_CASE("determinism: identical output files for one and two threads, and across runs") {
  const fs::path d = scratch("determinism");
  auto sweep_file = [&](const std::string& app, const std::string& args, const std::string& name) {
    const fs::path p = d / name;
    const Outcome r = run_app(app, split_args(args + " --out " + p.string()));
    INFO(app << " " << args << ": " << r.err);
    REQUIRE(r.code == 0);
    return slurp(p);
  };
  const std::string exact = sweep_model + "--Y 0.1 --Omega 0.3:2.5:12 --method time:exact";
  const std::string one = sweep_file("nlh-sweep", exact + " --threads 1", "one.csv");
  CHECK(one == sweep_file("nlh-sweep", exact + " --threads 2", "two.csv"));
  CHECK(one == sweep_file("nlh-sweep", exact + " --threads 2", "two_again.csv"));
  CHECK_FALSE(has_nan_text(one));
  const std::string tanh = "--mass 1 --stiffness 39.48 --c3 0.02 --c1 0.5 --fs 0.3 --Y 0.05 --Omega 0.5:2:9 --method time:tanh=1e-3";
  CHECK(sweep_file("nlh-sweep", tanh + " --threads 1", "tanh1.csv") ==
        sweep_file("nlh-sweep", tanh + " --threads 2", "tanh2.csv"));
  const std::string level = sweep_model + "--Omega 1.1 --Y 0.01:0.3:10 --method time:exact";
  CHECK(sweep_file("nlh-level", level + " --threads 1", "level1.csv") ==
        sweep_file("nlh-level", level + " --threads 2", "level2.csv"));
  // The virtual rig: the same seed gives the same records byte for byte.
  std::vector<std::string> sets[2];
  for (int run = 0; run < 2; ++run) {
    const fs::path out = d / ("rig" + std::to_string(run));
    const Outcome r = run_app("nlh-virtual-rig", split_args("--out " + out.string() +
                                                            " --stiffness 39.48 --c1 0.5 --fs 0.2 --duration 2 "
                                                            "--frequencies-hz 0.8,1.2 --seed 11"));
    REQUIRE(r.code == 0);
    for (const std::string& f : files_in(out)) sets[run].push_back(f + "\n" + slurp(out / f));
  }
  CHECK(sets[0].size() == 2);
  CHECK(sets[0] == sets[1]);
}
