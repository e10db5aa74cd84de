// The alternating frequency-time residual of multi-harmonic harmonic balance
// and its derivatives, for any oscillator.
//
// With theta = w t the periodic response of  M z'' + f(z, z') = m w^2 Y sin(theta - phi)
// is sought as a truncated Fourier series x (aft.hpp). The residual is the
// Galerkin projection of the equation of motion on the same basis:
//   R(x) = L(w) x + P f(E x, w E' x) - F_ext,   L = diag(0, -M w^2 k^2).
// Smooth laws are sampled through Oscillator::forces; set-valued laws either
// exactly by the dynamic Lagrangian (dynamic_lagrangian.hpp) or tanh-regularised
// with a velocity scale eps. Laws with internal states (friction with memory)
// are sampled along the periodic orbit of their states given z(t), z'(t)
// (law_states.hpp).
//
// Exact friction: the truncated motion needs the friction force lambda_u =
// -(L x + P f - F_ext) (sampled). The friction force lambda and the velocity u
// that sticks and slips as the law says differ from (lambda_u, v) by the motion
// of the harmonics above H, which the mass dominates:
//   M (u - v)' + beta (u - v) = lambda_u - lambda,
// stepped over the period sample by sample (implicit Euler, h = T / N): each
// step is the dynamic Lagrangian prediction-correction with penalty M / h + beta
// and the defect u - v carried from the step before. The balance is
//   R = M w P(v - u) = 0,
// so u's first H harmonics are the series and the Galerkin equation of motion
// P(lambda - lambda_u) = 0 holds. A constant penalty in place of M d/dt (the
// scheme before) gave large errors in Z near the threshold in
// bench_hb_friction: the high harmonics of a stick-slip velocity obey the mass,
// not a damper. beta, the linear damping at rest (at least 0.5 M w), makes the
// period map of u - v contract while the mass slides the whole period. The
// steps use samples half a spacing off the AFT grid: a symmetric orbit at
// resonance reverses exactly at theta = 0, and a reversal on a sample puts the
// solution on a kink of R, where Newton stalls.
//
// Jacobian: analytic without states,
//   J_s = L + P diag(df/dz) E + w P diag(df/dv) E'   (Galerkin products, aft.hpp);
// exact friction: the derivatives of u - v carried through the steps with the
// samples (dR/dw, dR/dY by differences); with internal states by forward
// differences (each column re-solves the periodic states), which converge
// because the states depend smoothly on x.
#pragma once
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <memory>
#include <utility>
#include <vector>

#include "../law_states.hpp"
#include "../oscillator.hpp"
#include "aft.hpp"
#include "dynamic_lagrangian.hpp"

namespace nlh {

/// How the residual treats the set-valued laws of its oscillator.
enum class AftFriction { none, tanh, lagrangian };

template <class Osc>
class AftResidual {
 public:
  static constexpr int state_count = Osc::state_count;

  AftResidual(const Osc& osc, int harmonics, int samples, AftFriction friction)
      : osc_(osc), H_(harmonics), n_(2 * harmonics + 1), N_(samples), friction_(friction),
        limits_(stick_limits_of(osc)), basis_(aft_basis(harmonics, samples)),
        fbasis_(friction == AftFriction::lagrangian ? aft_basis(harmonics, samples, 0.5) : basis_) {
    for (Eigen::VectorXd* v : {&z_, &v_, &f_, &fz_, &fv_, &fh_, &fl_, &zs_, &vs_, &lam_, &lh_, &lo_, &u_, &defect_})
      v->setZero(N_);
    growth_.assign(std::size_t(N_), 0.0);
    phase_.assign(std::size_t(N_), 0);
    states_.assign(std::size_t(N_) * std::max(state_count, 1), 0.0);
    state_start_.assign(std::size_t(std::max(state_count, 1)), 0.0);
    if constexpr (state_count > 0) osc_.rest_states(state_start_.data());
    J_.setZero(n_, n_);
  }

  Osc& oscillator() { return osc_; }
  const Osc& oscillator() const { return osc_; }
  const AftBasis& basis() const { return *basis_; }
  AftFriction friction() const { return friction_; }
  int harmonics() const { return H_; }
  int size() const { return n_; }
  int time_samples() const { return N_; }
  double eps() const { return eps_; }
  void set_eps(double eps) { eps_ = eps; }
  /// beta [N s/m] of the exact-friction step (see the header comment): the damping
  /// set (linear damping at rest, above velocity weakening), at least 0.5 M w at
  /// the current w, so that a sweep in w solves the same equations as single solves.
  double closure_damping() const { return std::max(beta_, 0.5 * osc_.M * osc_.excitation.w); }
  void set_closure_damping(double beta) { beta_ = beta; }

  /// R(x) at the current excitation; with `jacobian` also dR/dx, and with `parameters`
  /// dR/dw and dR/dY (exact friction: differences, so Newton skips them).
  void evaluate(const Eigen::VectorXd& x, bool jacobian, bool parameters = true) {
    if constexpr (state_count > 0) {
      if (jacobian) return differences(x);
    }
    sample(x);
    project(x, jacobian);
    if (jacobian && parameters && friction_ == AftFriction::lagrangian) parameter_differences(x);
  }
  /// The samples of x (z, v, law forces); project() then gives R.
  void sample(const Eigen::VectorXd& x) {
    const AftBasis& b = *basis_;
    z_.noalias() = b.E * x;
    v_.noalias() = b.Ed * x;
    v_ *= osc_.excitation.w;
    if (friction_ == AftFriction::lagrangian) {
      zs_.noalias() = fbasis_->E * x;
      vs_.noalias() = fbasis_->Ed * x;
      vs_ *= osc_.excitation.w;
    }
    if constexpr (state_count > 0) periodic_law_states(x);
    const FrictionPhase phase = friction_ == AftFriction::lagrangian ? FrictionPhase::stuck : FrictionPhase::smooth;
    const double eps = friction_ == AftFriction::tanh ? eps_ : 1.0;
    for (int j = 0; j < N_; ++j) {
      ForceSample s;
      if constexpr (state_count > 0) s = osc_.forces_with_states(z_[j], v_[j], &states_[std::size_t(j) * state_count], phase, eps);
      else s = osc_.forces(z_[j], v_[j], phase, eps);
      f_[j] = s.total;
      fz_[j] = s.dz;
      fv_[j] = s.dv;
      fh_[j] = s.role[int(Power::harvested)];
      fl_[j] = s.role[int(Power::lost)];
    }
  }
  /// R (and with `jacobian` its derivatives, laws without states) from the samples of the last sample(x).
  void project(const Eigen::VectorXd& x, bool jacobian) {
    linear_and_smooth(x);
    R_ = Rlin_;
    if (jacobian) smooth_jacobian(x);
    if (friction_ == AftFriction::lagrangian) step_friction(jacobian);
  }

  const Eigen::VectorXd& residual() const { return R_; }
  const Eigen::MatrixXd& jacobian() const { return J_; }
  const Eigen::VectorXd& dR_dw() const { return dR_dw_; }
  const Eigen::VectorXd& dR_dY() const { return dR_dY_; }
  double force_scale() const { return force_scale_; }
  double relative_residual() const { return R_.norm() / force_scale_; }
  /// Added to dR/da0 when factoring: where the mass sticks the whole period any
  /// position holds, so the constant term is undetermined (R does not change).
  double constant_term_floor() const {
    return friction_ == AftFriction::lagrangian ? 1e-9 * std::max(J_.cwiseAbs().maxCoeff(), 1e-300) : 0.0;
  }

  // samples of the last evaluation
  const Eigen::VectorXd& z() const { return z_; }
  const Eigen::VectorXd& v() const { return v_; }
  const std::vector<int>& phase() const { return phase_; }  // 0 stuck, +1/-1 sliding (dynamic Lagrangian only)
  /// Velocity samples that stick and slip as the laws say (dynamic Lagrangian only; v() otherwise).
  const Eigen::VectorXd& stick_slip_velocity() const { return friction_ == AftFriction::lagrangian ? u_ : v_; }
  /// The series' velocity at the friction samples (half a spacing later with exact friction).
  const Eigen::VectorXd& stick_slip_grid_velocity() const { return friction_ == AftFriction::lagrangian ? vs_ : v_; }
  /// Average power of the harvested and of the lost laws (friction included, at its samples).
  double harvested_power() const { return (fh_.dot(v_) + lh_.dot(stick_slip_grid_velocity())) / N_; }
  double lost_power() const { return (fl_.dot(v_) + lo_.dot(stick_slip_grid_velocity())) / N_; }
  double stick_fraction() const {
    return double(std::count(phase_.begin(), phase_.end(), 0)) / N_;
  }

 private:
  // L x + P f - F_ext and the force scale
  void linear_and_smooth(const Eigen::VectorXd& x) {
    const HarmonicBase& e = osc_.excitation;
    const double w = e.w, M = osc_.M;
    Rlin_ = basis_->project(f_);
    const double fnl = Rlin_.norm();
    // drive m w^2 Y sin(th - phi) = m w^2 Y (cos(phi) sin th - sin(phi) cos th)
    const double F0 = osc_.m * w * w * e.Y;
    Fext_.setZero(n_);
    Fext_[1] = -F0 * std::sin(e.phi);
    Fext_[2] = F0 * std::cos(e.phi);
    Rlin_ -= Fext_;
    double linear_norm2 = 0.0;
    for (int k = 1; k <= H_; ++k) {
      const double l = -M * w * w * k * k;
      Rlin_[2 * k - 1] += l * x[2 * k - 1];
      Rlin_[2 * k] += l * x[2 * k];
      linear_norm2 += l * l * (x[2 * k - 1] * x[2 * k - 1] + x[2 * k] * x[2 * k]);
    }
    force_scale_ = std::max({F0, std::sqrt(linear_norm2), fnl, limits_.upper, -limits_.lower, 1e-300});
  }
  // Exact friction: lambda_u = -(L x + P f - F_ext) sampled, then the steps of the
  // header comment over a periodic defect d = u - v; R = -M w P d.
  void step_friction(bool jacobian) {
    const int n = n_;
    needed_.noalias() = fbasis_->E * (-Rlin_);
    if (jacobian) {
      needed_rows_.noalias() = -J_.transpose() * fbasis_->Et;  // column j: d needed_j / dx
      rows_.setZero(n, N_);
    }
    periodic_defect(jacobian);
    u_ = vs_ + defect_;
    R_ = -osc_.M * osc_.excitation.w * fbasis_->project(defect_);
    if (!jacobian) return;
    J_.noalias() = fbasis_->Q.topRows(n) * rows_.transpose();
    J_.bottomRows(n - 1) *= 2.0;
    J_ *= -osc_.M * osc_.excitation.w;
  }
  // The periodic defect. A stuck sample forgets the defect, so once two
  // consecutive periods stick and end in the same state the orbit is periodic
  // (and so are its rows). A period without a stuck sample: Newton on the
  // (piecewise affine) period map d_end = A d_start + b, then the rows of the
  // fixed point, D_j += growth_j D_0 with D_0 = B / (1 - A).
  void periodic_defect(bool jacobian) {
    double d = 0.0;
    prev_row_.setZero(n_);
    bool stuck = periodic_pass(d, jacobian), stuck_before = false;
    for (int it = 0; it < 60; ++it) {
      const double start = d_start_, end = d;
      if (stuck) {
        if (stuck_before && end == start) return;
        stuck_before = true;
        stuck = periodic_pass(d, jacobian);  // from the end state, rows carried
        continue;
      }
      stuck_before = false;
      const double A = growth_[std::size_t(N_ - 1)];
      const double scale = std::max(defect_.cwiseAbs().maxCoeff(), 1e-300);
      if (std::abs(end - start) <= 1e-13 * scale) break;
      d = start + (end - start) / (1.0 - A);
      prev_row_.setZero(n_);
      stuck = periodic_pass(d, jacobian);
    }
    if (!jacobian || stuck) return;
    const double A = growth_[std::size_t(N_ - 1)];
    const Eigen::VectorXd D0 = rows_.col(N_ - 1) / (1.0 - A);
    for (int j = 0; j < N_; ++j) rows_.col(j) += growth_[std::size_t(j)] * D0;
  }
  // One period of steps from the defect d (before sample 0) and its row; d and
  // prev_row_ end as the defect and row of the last sample. Returns whether a
  // sample stuck. growth_[j] = d defect_j / d (start defect).
  bool periodic_pass(double& d, bool jacobian) {
    const double w = osc_.excitation.w, inertia = osc_.M * w * N_ / (2.0 * pi), eps = inertia + closure_damping();
    d_start_ = d;
    double growth = 1.0;
    bool stuck = false;
    for (int j = 0; j < N_; ++j) {
      const double needed = needed_[j] + inertia * d;
      const FrictionProjection p = project_friction(osc_, limits_, zs_[j], vs_[j], needed, eps);
      lam_[j] = p.force;
      phase_[std::size_t(j)] = p.phase;
      lh_[j] = p.force * p.share[int(Power::harvested)];
      lo_[j] = p.force * p.share[int(Power::lost)];
      d = (needed - p.force) / eps;  // u - v: eps u + lambda = needed + eps v
      defect_[j] = d;
      stuck = stuck || p.phase == 0;
      growth *= (1.0 - p.d_needed) * inertia / eps;
      growth_[std::size_t(j)] = growth;
      if (!jacobian) continue;
      // d defect = ((1 - l) d needed - eps l dv - lambda_z dz) / eps, d needed = d lambda_u + inertia d prev
      const double l = p.d_needed;
      rows_.col(j) = ((1.0 - l) * (needed_rows_.col(j) + inertia * prev_row_) - l * eps * w * fbasis_->Edt.col(j) -
                      p.dz * fbasis_->Et.col(j)) / eps;
      prev_row_ = rows_.col(j);
    }
    return stuck;
  }
  // dR/dw and dR/dY of exact friction by forward differences (the step h depends on w)
  void parameter_differences(const Eigen::VectorXd& x) {
    const Eigen::VectorXd R0 = R_;
    const Eigen::MatrixXd J0 = J_;
    HarmonicBase& e = osc_.excitation;
    const double w = e.w, Y = e.Y, hw = 1e-7 * w, hY = 1e-7 * std::max(Y, 1e-12);
    auto residual_at = [&](double ww, double YY) {
      e.w = ww;
      e.Y = YY;
      sample(x);
      project(x, false);
      return R_;
    };
    dR_dw_ = (residual_at(w + hw, Y) - R0) / hw;
    dR_dY_ = (residual_at(w, Y + hY) - R0) / hY;
    residual_at(w, Y);  // the samples of x itself
    R_ = R0;
    J_ = J0;
  }
  // J_s, dRlin/dw, dRlin/dY
  void smooth_jacobian(const Eigen::VectorXd& x) {
    const AftBasis& b = *basis_;
    const HarmonicBase& e = osc_.excitation;
    const double w = e.w, M = osc_.M;
    const Eigen::VectorXd cz = b.Q * fz_, cv = b.Q * fv_;
    J_.setZero(n_, n_);
    add_galerkin_products(cz, &cv, w, J_);
    for (int k = 1; k <= H_; ++k) {
      J_(2 * k - 1, 2 * k - 1) -= M * w * w * k * k;
      J_(2 * k, 2 * k) -= M * w * w * k * k;
    }
    // dR/dw at fixed coefficients: v = w E' x, L ~ w^2, drive ~ w^2
    dR_dw_ = b.project(fv_.cwiseProduct(v_) / w);
    for (int k = 1; k <= H_; ++k) {
      dR_dw_[2 * k - 1] -= 2.0 * M * w * k * k * x[2 * k - 1];
      dR_dw_[2 * k] -= 2.0 * M * w * k * k * x[2 * k];
    }
    dR_dw_ -= 2.0 / w * Fext_;
    dR_dY_.setZero(n_);  // the drive is linear in Y
    dR_dY_[1] = osc_.m * w * w * std::sin(e.phi);
    dR_dY_[2] = -osc_.m * w * w * std::cos(e.phi);
  }
  // the law states along z(t), z'(t): each law's periodic orbit, sampled at theta_j
  void periodic_law_states(const Eigen::VectorXd& x) {
    const double w = osc_.excitation.w, T = 2.0 * pi / w;
    auto motion = [&](double t) {
      const SeriesValue s = series_at(x, w * t);
      return std::pair<double, double>{s.z, w * s.dz};
    };
    const double size = std::max(z_.cwiseAbs().maxCoeff(), 1e-12);
    osc_.for_each_law_with_states([&](const auto& law, int offset) {
      constexpr int n = state_count_v<std::decay_t<decltype(law)>>;
      std::vector<double> samples(std::size_t(N_) * n);
      const auto s0 = periodic_states_along(law, motion, T, N_, size, &state_start_[std::size_t(offset)], samples.data());
      std::copy(s0.begin(), s0.end(), state_start_.begin() + offset);
      for (int j = 0; j < N_; ++j)
        for (int i = 0; i < n; ++i) states_[std::size_t(j) * state_count + offset + i] = samples[std::size_t(j) * n + i];
    });
  }
  // R at x, and dR/dx, dR/dw, dR/dY by forward differences (laws with states)
  void differences(const Eigen::VectorXd& x) {
    sample(x);
    project(x, false);
    const Eigen::VectorXd R0 = R_;
    const double scale = std::max(x.cwiseAbs().maxCoeff(), 1e-9);
    Eigen::VectorXd xp = x;
    J_.resize(n_, n_);
    for (int c = 0; c < n_; ++c) {
      const double h = 1e-7 * scale;
      xp[c] = x[c] + h;
      sample(xp);
      project(xp, false);
      J_.col(c) = (R_ - R0) / h;
      xp[c] = x[c];
    }
    HarmonicBase& e = osc_.excitation;
    const double w = e.w, Y = e.Y, hw = 1e-7 * w, hY = 1e-7 * std::max(Y, 1e-12);
    e.w = w + hw;
    sample(x);
    project(x, false);
    dR_dw_ = (R_ - R0) / hw;
    e.w = w;
    e.Y = Y + hY;
    sample(x);
    project(x, false);
    dR_dY_ = (R_ - R0) / hY;
    e.Y = Y;
    sample(x);  // the samples and residual of x itself
    project(x, false);
  }

  Osc osc_;
  int H_, n_, N_;
  AftFriction friction_;
  StickLimits limits_;
  double eps_ = 1.0, beta_ = 1.0, force_scale_ = 1.0, d_start_ = 0.0;
  std::shared_ptr<const AftBasis> basis_, fbasis_;  // the samples; those of exact friction
  Eigen::VectorXd z_, v_, f_, fz_, fv_, fh_, fl_;         // samples: motion, smooth law forces
  Eigen::VectorXd zs_, vs_;                                // motion at the friction samples
  Eigen::VectorXd needed_, lam_, lh_, lo_, u_, defect_;   // samples: friction needed, exact, by role; u, u - v
  Eigen::MatrixXd needed_rows_, rows_;                      // d needed_j / dx, d defect_j / dx (n x N)
  Eigen::VectorXd prev_row_;
  std::vector<double> growth_;                             // d defect_j / d (start defect)
  std::vector<int> phase_;
  std::vector<double> states_, state_start_;               // law states at the samples; at theta = 0
  Eigen::VectorXd R_, Rlin_, Fext_, dR_dw_, dR_dY_;
  Eigen::MatrixXd J_;
};

}  // namespace nlh
