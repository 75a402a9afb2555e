// The Fisher information of a least-squares problem at its current
// parameters, J^T J, made unit-free, and the covariance and determinacy
// that follow from it. Used instead of ceres::Covariance so that a
// rank-deficient problem is a status (with the directions the data do not
// determine) rather than a log line on stderr.
#ifndef MAGCAL_ESTIMATORS_COMMON_INFORMATION_H_
#define MAGCAL_ESTIMATORS_COMMON_INFORMATION_H_

#include <string>
#include <vector>

#include <Eigen/Core>

namespace ceres {
class Problem;
}

namespace magcal::internal {

struct Information {
  bool evaluated = false;  // the Jacobian could be evaluated (finite)
  // J^T J over the blocks, in the order given, in parameter units.
  Eigen::MatrixXd h;
  // The unit-free (Jacobi-scaled) information D H D, D = diag(1/sqrt(H_jj)):
  // its eigenvalues (ascending) and eigenvectors. A parameter scaled by any
  // constant leaves them unchanged, so the ratio below is a property of the
  // design, not of the units.
  Eigen::VectorXd eigenvalues;
  Eigen::MatrixXd eigenvectors;
  Eigen::VectorXd scale;  // D
  // Smallest over largest eigenvalue (0 when a column of J is zero).
  double ratio = 0.0;

  // H^-1 (the covariance of unit-weight residuals), from the scaled
  // eigen-decomposition; false when ratio is below min_ratio.
  bool Covariance(double min_ratio, Eigen::MatrixXd* covariance) const;
};

// The parameters whose standard error sqrt(C_jj) exceeds max_fraction of
// their natural scale (scale(j): the size the parameter has, in its own
// units): the second test of determinacy, for directions that Jacobi scaling
// hides (a parameter whose whole column is tiny is rescaled to unit norm).
// Sets *worst to the largest ratio.
std::vector<int> PoorlyDetermined(const Eigen::MatrixXd& covariance,
                                  const Eigen::VectorXd& scale, double max_fraction,
                                  double* worst);

// The message of a fit whose parameters the data do not determine, in its
// two forms. names[j] names parameter j in the user's terms; `advice` is the
// estimator's sentence on what data would determine it.
// By the second test (PoorlyDetermined): the parameters `poor`, the largest
// ratio `worst` of a standard error to its scale and the limit max_fraction.
std::string UndeterminedMessage(const std::vector<std::string>& names,
                                const std::vector<int>& poor, double worst,
                                double max_fraction, const std::string& advice);
// By the first: the ratio of `info` against min_ratio and the parameters that
// make up the direction the data do not see (the eigenvector of the smallest
// eigenvalue, its components of at least 0.3).
std::string UndeterminedMessage(const std::vector<std::string>& names,
                                const Information& info, double min_ratio,
                                const std::string& advice);

// Evaluates the Jacobian of every residual block of `problem` with respect
// to `blocks` at the blocks' current values,
// loss functions applied as Ceres applies them.
Information EvaluateInformation(ceres::Problem* problem,
                                const std::vector<double*>& blocks);

}  // namespace magcal::internal

#endif  // MAGCAL_ESTIMATORS_COMMON_INFORMATION_H_
