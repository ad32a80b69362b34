#include "dshumanoid/ds/stability.hpp"

#include <Eigen/Eigenvalues>
#include <sstream>
#include <stdexcept>

namespace dshumanoid {

double max_symmetric_eigenvalue(const Eigen::Ref<const Eigen::MatrixXd>& A) {
  const Eigen::MatrixXd S = 0.5 * (A + A.transpose());
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(S, Eigen::EigenvaluesOnly).eigenvalues().maxCoeff();
}

void require_finite(const Eigen::Ref<const Eigen::MatrixXd>& x, const char* what, const char* detail) {
  for (Eigen::Index j = 0; j < x.cols(); ++j)
    for (Eigen::Index i = 0; i < x.rows(); ++i)
      if (!std::isfinite(x(i, j))) {
        std::ostringstream msg;
        msg << what << detail << ": entry (" << i << ", " << j << ") is " << x(i, j);
        throw std::invalid_argument(msg.str());
      }
}

void require_symmetric_negative_definite(const Eigen::Ref<const Eigen::MatrixXd>& A, Eigen::Index n,
                                         const std::string& what) {
  if (A.rows() != n || A.cols() != n) {
    std::ostringstream msg;
    msg << what << " must be " << n << " x " << n << ", got " << A.rows() << " x " << A.cols();
    throw std::invalid_argument(msg.str());
  }
  require_finite(A, what.c_str());
  const double asym = (A - A.transpose()).cwiseAbs().maxCoeff();
  if (asym > 1e-12 * std::max(1.0, A.cwiseAbs().maxCoeff())) {
    std::ostringstream msg;
    msg << what << " must be symmetric (stability condition), max |A - A'| = " << asym;
    throw std::invalid_argument(msg.str());
  }
  const double lmax = max_symmetric_eigenvalue(A);
  if (!(lmax < 0.0)) {
    std::ostringstream msg;
    msg << what << " must be negative definite (stability condition), its largest eigenvalue is " << lmax;
    throw std::invalid_argument(msg.str());
  }
}

}  // namespace dshumanoid
