// Shared helpers for magcal's tests.
#ifndef MAGCAL_TESTS_TEST_UTIL_H_
#define MAGCAL_TESTS_TEST_UTIL_H_

#include <cmath>
#include <string>

#include <Eigen/Core>
#include <gtest/gtest.h>

#include "magcal/simulator.h"

namespace magcal::testing {

// Compares two Eigen objects element by element: relative tolerance where
// |expected| > 1, absolute below (manif's approach near zero).
template <typename A, typename B>
::testing::AssertionResult EigenNear(const A& actual, const B& expected,
                                     double tol) {
  if (actual.rows() != expected.rows() || actual.cols() != expected.cols()) {
    return ::testing::AssertionFailure() << "size mismatch";
  }
  for (Eigen::Index i = 0; i < actual.rows(); ++i) {
    for (Eigen::Index j = 0; j < actual.cols(); ++j) {
      const double a = actual(i, j), e = expected(i, j);
      const double scale = std::max(1.0, std::abs(e));
      if (!(std::abs(a - e) <= tol * scale)) {
        return ::testing::AssertionFailure()
               << "element (" << i << "," << j << "): " << a << " vs " << e
               << " (diff " << a - e << ", tol " << tol * scale << ")\n"
               << "actual:\n" << actual << "\nexpected:\n" << expected;
      }
    }
  }
  return ::testing::AssertionSuccess();
}

// A sensor that is not diagonal and has no round numbers: scale differences,
// non-orthogonality and soft iron, offset of a few uT.
inline SensorModel NonDiagonalSensor() {
  SensorModel s;
  s.w << 1.0731, 0.0213, -0.0147,
         0.0089, 0.9418, 0.0311,
        -0.0262, 0.0175, 1.1123;
  s.offset << 3.719, -1.284, 0.4517;
  return s;
}

inline std::string TestDataPath(const std::string& name) {
  return std::string(MAGCAL_TEST_DATA_DIR) + "/" + name;
}

}  // namespace magcal::testing

#endif  // MAGCAL_TESTS_TEST_UTIL_H_
