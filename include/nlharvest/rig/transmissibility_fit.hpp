// Mechanical damping c'm (and optionally the friction fs) of the ball-screw rig
// from a measured open-circuit transmissibility (Section 4, Figure 8): instead
// of "changing its value iteratively", a nonlinear least-squares fit by
// Levenberg-Marquardt (Eigen's unsupported NonLinearOptimization module).
//
// Data: a CSV with columns f_hz, Y_m, Z_m (stepped-sine base amplitude Y and
// relative amplitude Z at each frequency), read by nlh::read_table so every
// error names the file, line and column.
//
// Residuals: r_i = (Z_model(f_i, Y_i; c'm, fs) - Z_i) / Y_i, i.e. errors in
// |Z/Y|, with Z_model the periodic steady state of the open-circuit rig
// (exact stick-slip, half peak-to-peak, as a stepped-sine test measures it) or
// its first-harmonic balance. Parameters are fitted as logarithms (keeps them
// positive); the Jacobian is by central differences with a step far above the
// steady-state solver's tolerance. Standard errors: Cov = s^2 (J^T J)^-1 with
// s^2 = RSS / (n - p), mapped to c'm and fs by the delta method; the interval
// is value +- t_{(1+confidence)/2, n-p} * standard error.
//
// Use the time-domain model for measured (stick-slip) data: the first-harmonic
// model is biased there (on a 24-point curve simulated with c'm = 170 N s/m it
// returned 176). It is exact for its own data and fast, which the coverage test uses.
#pragma once
#include <unsupported/Eigen/NonLinearOptimization>

#include <Eigen/Dense>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "../table.hpp"
#include "ball_screw_rig.hpp"

namespace nlh::rig {

/// A measured (or simulated) transmissibility curve.
struct TransmissibilityData {
  std::string file;
  std::vector<double> f_hz, Y, Z;   // Hz, m, m
  std::vector<std::size_t> lines;   // source line of each row (0 when built in memory)
  std::size_t size() const { return f_hz.size(); }
};

/// Checks the rows of a curve (positive f and Y, non-negative Z) and that it has more
/// points than `parameters`; errors name the file, line and column.
inline void validate_transmissibility(const TransmissibilityData& d, int parameters, std::size_t header_line = 0,
                                      std::size_t f_col = 1, std::size_t Y_col = 2, std::size_t Z_col = 3) {
  for (std::size_t i = 0; i < d.size(); ++i) {
    const std::size_t line = i < d.lines.size() ? d.lines[i] : 0;
    if (!(d.f_hz[i] > 0))
      throw input_error(d.file, line, f_col, "frequency f_hz must be > 0, got " + std::to_string(d.f_hz[i]));
    if (!(d.Y[i] > 0))
      throw input_error(d.file, line, Y_col, "base amplitude Y_m must be > 0, got " + std::to_string(d.Y[i]));
    if (!(d.Z[i] >= 0))
      throw input_error(d.file, line, Z_col, "relative amplitude Z_m must be >= 0, got " + std::to_string(d.Z[i]));
  }
  if (d.size() <= std::size_t(parameters)) {
    const std::size_t line = d.lines.empty() ? header_line : d.lines.back();
    throw input_error(d.file, line, f_col,
                      std::to_string(d.size()) + " data row(s) for " + std::to_string(parameters) +
                          " fitted parameter(s): a fit with standard errors needs more points than parameters");
  }
}

/// Reads f_hz, Y_m, Z_m from a CSV (other columns are ignored).
inline TransmissibilityData read_transmissibility(const std::string& path, int parameters = 1) {
  const Table t = read_table(path);
  // header line, for errors about columns: the first line that is neither blank nor a comment
  std::size_t header_line = 0;
  {
    std::ifstream in(path);
    std::string line;
    for (std::size_t n = 1; std::getline(in, line); ++n) {
      const auto a = line.find_first_not_of(" \t\r");
      if (a != std::string::npos && line[a] != '#') { header_line = n; break; }
    }
  }
  std::size_t col[3];
  const char* names[3] = {"f_hz", "Y_m", "Z_m"};
  for (int c = 0; c < 3; ++c) {
    const long i = t.index(names[c]);
    if (i < 0) {
      std::string have;
      for (const auto& n : t.names) have += (have.empty() ? "" : ", ") + n;
      throw input_error(path, header_line, t.names.size() + 1,
                        std::string("missing column '") + names[c] +
                            "' (a transmissibility curve needs f_hz, Y_m, Z_m; the header has " + have + ")");
    }
    col[c] = std::size_t(i);
  }
  TransmissibilityData d;
  d.file = path;
  d.f_hz = t.columns[col[0]];
  d.Y = t.columns[col[1]];
  d.Z = t.columns[col[2]];
  d.lines = t.lines;
  validate_transmissibility(d, parameters, header_line, col[0] + 1, col[1] + 1, col[2] + 1);
  return d;
}

/// Quantile of the standard normal distribution (Newton on erfc, ~1e-15).
inline double normal_quantile(double p) {
  if (!(p > 0 && p < 1)) throw InvalidParameter("normal_quantile: p must be in (0, 1)");
  double x = 0.0;
  for (int i = 0; i < 100; ++i) {
    const double cdf = 0.5 * std::erfc(-x / std::sqrt(2.0));
    const double pdf = std::exp(-0.5 * x * x) / std::sqrt(2.0 * pi);
    const double step = (cdf - p) / std::max(pdf, 1e-300);
    x -= std::max(-2.0, std::min(2.0, step));
    if (std::abs(step) < 1e-15) break;
  }
  return x;
}

/// Quantile of Student's t with nu degrees of freedom: Cornish-Fisher expansion
/// (Abramowitz & Stegun 26.7.5), within 2e-3 of the exact value for nu >= 3.
inline double student_t_quantile(double p, double nu) {
  require_positive("degrees of freedom", nu);
  const double z = normal_quantile(p), z2 = z * z;
  const double g1 = (z2 + 1) * z / 4;
  const double g2 = ((5 * z2 + 16) * z2 + 3) * z / 96;
  const double g3 = (((3 * z2 + 19) * z2 + 17) * z2 - 15) * z / 384;
  const double g4 = ((((79 * z2 + 776) * z2 + 1482) * z2 - 1920) * z2 - 945) * z / 92160;
  return z + g1 / nu + g2 / (nu * nu) + g3 / (nu * nu * nu) + g4 / (nu * nu * nu * nu);
}

struct TransmissibilityFitOptions {
  bool fit_fs = false;                     // else fs stays at the rig's value (e.g. from eq. 14-15)
  PowerModel model = PowerModel::time_domain;
  double cm_start = 100.0;                 // N s/m
  double fs_start = -1.0;                  // N; < 0: the rig's fs
  double confidence = 0.95;
  int max_evaluations = 400;               // residual evaluations (each: one steady state per point)
  double relative_step = 1e-4;             // finite-difference step in log(parameter)
  // Z to ~1e-10 relative, so central differences with relative_step carry ~1e-6 noise
  SteadyStateOptions steady = [] {
    SteadyStateOptions o;
    o.integration.rtol = 1e-10;
    return o;
  }();
  void validate() const {
    require_positive("cm_start", cm_start);
    if (fit_fs && fs_start >= 0) require_positive("fs_start", fs_start);
    if (!(confidence > 0 && confidence < 1)) throw InvalidParameter("parameter 'confidence' must be in (0, 1)");
    if (max_evaluations < 1) throw InvalidParameter("parameter 'max_evaluations' must be >= 1");
    require_positive("relative_step", relative_step);
    steady.validate();
  }
};

struct FittedParameter {
  std::string name;            // "cm_prime" [N s/m] or "fs" [N]
  double value = 0;
  double standard_error = 0;
  double ci_low = 0, ci_high = 0;
};

struct TransmissibilityFit {
  std::vector<FittedParameter> parameters;    // cm_prime, then fs if fitted
  RigConstants rig;                           // the input rig with the estimates in place
  std::vector<double> Z_model;                // m, model at the data points
  double rms_residual = 0;                    // of Z/Y (dimensionless): sqrt(RSS / n)
  double residual_sd = 0;                     // sqrt(RSS / (n - p))
  double t_quantile = 0;                      // used for the interval
  double confidence = 0.95;
  int points = 0, evaluations = 0, iterations = 0;
  int status = 0;                             // Eigen LevenbergMarquardtSpace::Status
  const FittedParameter& cm_prime() const { return parameters.front(); }
};

namespace detail {
/// Open-circuit transmissibility residuals as a function of log-parameters.
struct TransmissibilityResiduals {
  const TransmissibilityData* data;
  RigConstants rig;
  TransmissibilityFitOptions options;
  int p;
  mutable int evaluations = 0;

  int inputs() const { return p; }
  int values() const { return int(data->size()); }

  RigConstants at(const Eigen::VectorXd& theta) const {
    RigConstants r = rig;
    r.cm_prime = std::exp(theta[0]);
    if (p > 1) r.fs = std::exp(theta[1]);
    return r;
  }
  double model_Z(const RigConstants& r, std::size_t i) const {
    const RigOscillator osc = rig_oscillator(r, Circuit::open, HarmonicBase{data->Y[i], 2 * pi * data->f_hz[i], 0});
    if (options.model == PowerModel::first_harmonic) return solve_first_harmonic(osc).Z;
    return steady_state(osc, options.steady).Z;
  }
  int operator()(const Eigen::VectorXd& theta, Eigen::VectorXd& r) const {
    ++evaluations;
    const RigConstants rc = at(theta);
    for (std::size_t i = 0; i < data->size(); ++i) r[Eigen::Index(i)] = (model_Z(rc, i) - data->Z[i]) / data->Y[i];
    return 0;
  }
  int df(const Eigen::VectorXd& theta, Eigen::MatrixXd& J) const {
    const double h = options.relative_step;
    Eigen::VectorXd rp(values()), rm(values());
    for (int j = 0; j < p; ++j) {
      Eigen::VectorXd tp = theta, tm = theta;
      tp[j] += h;
      tm[j] -= h;
      (*this)(tp, rp);
      (*this)(tm, rm);
      J.col(j) = (rp - rm) / (2 * h);
    }
    return 0;
  }
};
}  // namespace detail

/// Fits c'm (and fs if options.fit_fs) of the open-circuit rig to the curve.
inline TransmissibilityFit fit_transmissibility(const TransmissibilityData& data, const RigConstants& rig,
                                                TransmissibilityFitOptions options = {}) {
  rig.validate();
  options.validate();
  const int p = options.fit_fs ? 2 : 1;
  validate_transmissibility(data, p);
  const double fs0 = options.fs_start >= 0 ? options.fs_start : rig.fs;
  if (options.fit_fs && !(fs0 > 0))
    throw InvalidParameter("fitting fs needs a positive start value (fs_start or the rig's fs)");

  detail::TransmissibilityResiduals f{&data, rig, options, p};
  Eigen::VectorXd theta(p);
  theta[0] = std::log(options.cm_start);
  if (p > 1) theta[1] = std::log(fs0);

  Eigen::LevenbergMarquardt<detail::TransmissibilityResiduals> lm(f);
  lm.parameters.maxfev = options.max_evaluations;
  lm.parameters.xtol = 1e-7;   // in log-parameters: 1e-7 relative, far below any standard error
  lm.parameters.ftol = 1e-12;
  const auto status = lm.minimize(theta);
  if (status == Eigen::LevenbergMarquardtSpace::ImproperInputParameters)
    throw InvalidParameter("transmissibility fit: improper input to Levenberg-Marquardt");

  TransmissibilityFit out;
  out.status = int(status);
  out.points = int(data.size());
  out.iterations = int(lm.iter);
  out.confidence = options.confidence;
  out.rig = f.at(theta);
  Eigen::VectorXd r(data.size());
  f(theta, r);
  Eigen::MatrixXd J(data.size(), p);
  f.df(theta, J);
  out.evaluations = f.evaluations;
  const double rss = r.squaredNorm();
  const int dof = out.points - p;
  out.rms_residual = std::sqrt(rss / out.points);
  out.residual_sd = std::sqrt(rss / dof);
  for (std::size_t i = 0; i < data.size(); ++i) out.Z_model.push_back(data.Z[i] + r[Eigen::Index(i)] * data.Y[i]);

  const Eigen::MatrixXd JtJ = J.transpose() * J;
  Eigen::FullPivLU<Eigen::MatrixXd> lu(JtJ);
  if (!lu.isInvertible() || !(JtJ.diagonal().minCoeff() > 0))
    throw InvalidParameter(data.file + ": the transmissibility curve does not determine the fitted parameter(s) "
                                       "(is the mass stuck at every point? raise Y or the frequencies)");
  const Eigen::MatrixXd cov = out.residual_sd * out.residual_sd * lu.inverse();
  out.t_quantile = student_t_quantile(0.5 * (1 + options.confidence), dof);
  const char* names[2] = {"cm_prime", "fs"};
  for (int j = 0; j < p; ++j) {
    FittedParameter q;
    q.name = names[j];
    q.value = std::exp(theta[j]);
    q.standard_error = q.value * std::sqrt(std::max(0.0, cov(j, j)));   // delta method from the log
    q.ci_low = q.value - out.t_quantile * q.standard_error;
    q.ci_high = q.value + out.t_quantile * q.standard_error;
    out.parameters.push_back(q);
  }
  return out;
}

}  // namespace nlh::rig
