// What Ceres' solver sees of a problem, for tests that compare two
// formulations of the same least-squares problem.
#ifndef MAGCAL_TESTS_PROBLEM_EVAL_H_
#define MAGCAL_TESTS_PROBLEM_EVAL_H_

#include <vector>

#include <ceres/crs_matrix.h>
#include <ceres/problem.h>
#include <gtest/gtest.h>

#include <Eigen/Core>

namespace magcal::testing {

// Cost, gradient and Gauss-Newton matrix of a problem as Ceres' solver sees
// them (a loss applied by its corrector): 0.5 sum rho, J^T r, J^T J, over the
// free parameters.
struct Evaluated {
  double cost = 0.0;
  Eigen::VectorXd gradient;
  Eigen::MatrixXd jtj;
};

inline Evaluated EvaluateProblem(ceres::Problem* problem) {
  Evaluated e;
  std::vector<double> gradient;
  ceres::CRSMatrix jacobian;
  ceres::Problem::EvaluateOptions options;
  options.apply_loss_function = true;
  EXPECT_TRUE(problem->Evaluate(options, &e.cost, nullptr, &gradient, &jacobian));
  e.gradient = Eigen::Map<Eigen::VectorXd>(gradient.data(), gradient.size());
  e.jtj = Eigen::MatrixXd::Zero(jacobian.num_cols, jacobian.num_cols);
  Eigen::VectorXd row(jacobian.num_cols);
  for (int r = 0; r < jacobian.num_rows; ++r) {
    row.setZero();
    for (int k = jacobian.rows[r]; k < jacobian.rows[r + 1]; ++k) {
      row(jacobian.cols[k]) = jacobian.values[k];
    }
    e.jtj += row * row.transpose();
  }
  return e;
}

}  // namespace magcal::testing

#endif  // MAGCAL_TESTS_PROBLEM_EVAL_H_
