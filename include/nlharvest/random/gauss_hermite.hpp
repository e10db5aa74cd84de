// Gauss-Hermite quadrature for expectations over a standard normal variable:
// E[g(X)] ~ sum_i w_i g(x_i), X ~ N(0, 1), exact for polynomials of degree < 2n.
// Nodes and weights by Golub-Welsch: the eigenvalues of the Jacobi matrix of the
// probabilists' Hermite polynomials (off-diagonal sqrt(k)) and the squared first
// components of its eigenvectors.
#pragma once
#include <Eigen/Dense>

#include <cmath>
#include <vector>

#include "../force_law.hpp"

namespace nlh {

struct GaussHermite {
  std::vector<double> x, w;   // nodes (standard normal), weights summing to 1

  explicit GaussHermite(int n) {
    if (n < 1 || n > 400) throw InvalidParameter("Gauss-Hermite points must be 1 to 400");
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(n, n);
    for (int k = 1; k < n; ++k) J(k - 1, k) = J(k, k - 1) = std::sqrt(double(k));
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(J);
    for (int i = 0; i < n; ++i) {
      x.push_back(eig.eigenvalues()(i));
      w.push_back(eig.eigenvectors()(0, i) * eig.eigenvectors()(0, i));
    }
  }
  std::size_t size() const { return x.size(); }
};

}  // namespace nlh
