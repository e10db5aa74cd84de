// The multi-harmonic solver's analytic derivatives against central differences, shared by
// the smooth-law and the exact-friction harmonic-balance tests.
#pragma once
#include <nlharvest/harmonic_balance.hpp>

#include <catch2/catch.hpp>

namespace nlh::test {
/// At coefficients x and the solver's drive frequency w [rad/s] and base amplitude Y [m]
/// (passed again here): the Jacobian, dR/dw and dR/dY each equal central differences of
/// step h to `tolerance` x their norm.
template <class Solver>
void check_hb_derivatives(Solver& solver, const Eigen::VectorXd& x, double w, double Y, double h, double tolerance) {
  solver.evaluate(x, true);
  const Eigen::MatrixXd J = solver.jacobian();
  const Eigen::VectorXd dw = solver.dR_dw(), dY = solver.dR_dY();
  const Eigen::Index n = x.size();
  Eigen::MatrixXd Jfd(n, n);
  for (Eigen::Index c = 0; c < n; ++c) {
    Eigen::VectorXd xp = x, xm = x;
    xp[c] += h;
    xm[c] -= h;
    solver.evaluate(xp, false);
    const Eigen::VectorXd Rp = solver.residual();
    solver.evaluate(xm, false);
    Jfd.col(c) = (Rp - solver.residual()) / (2 * h);
  }
  CHECK((J - Jfd).norm() < tolerance * J.norm());
  solver.set_frequency(w + h);
  solver.evaluate(x, false);
  Eigen::VectorXd Rp = solver.residual();
  solver.set_frequency(w - h);
  solver.evaluate(x, false);
  CHECK(((Rp - solver.residual()) / (2 * h) - dw).norm() < tolerance * dw.norm());
  solver.set_frequency(w);
  solver.set_amplitude(Y + h);
  solver.evaluate(x, false);
  Rp = solver.residual();
  solver.set_amplitude(Y - h);
  solver.evaluate(x, false);
  CHECK(((Rp - solver.residual()) / (2 * h) - dY).norm() < tolerance * dY.norm());
}
}  // namespace nlh::test
