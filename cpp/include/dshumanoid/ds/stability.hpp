#pragma once
// Stability conditions of the paper's DS (eqs. 5, 8, 15): gain matrices symmetric negative definite.

#include <Eigen/Core>
#include <string>

namespace dshumanoid {

/// Largest eigenvalue of the symmetric part of A; A is symmetric negative definite iff
/// A == A' and this is < 0.
double max_symmetric_eigenvalue(const Eigen::Ref<const Eigen::MatrixXd>& A);

/// Throws std::invalid_argument naming `what` when A is not finite, not square of size n, not
/// symmetric (|A - A'| > 1e-12 |A|), or not negative definite (naming the largest eigenvalue).
void require_symmetric_negative_definite(const Eigen::Ref<const Eigen::MatrixXd>& A, Eigen::Index n,
                                         const std::string& what);

/// Throws std::invalid_argument naming `what` (and `detail`) when x is not finite; builds no
/// string unless it throws, so it is free in the hot path.
void require_finite(const Eigen::Ref<const Eigen::MatrixXd>& x, const char* what, const char* detail = "");

}  // namespace dshumanoid
