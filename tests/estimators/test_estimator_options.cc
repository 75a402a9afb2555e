// The options both least-squares fits share (magcal/estimator_options.h):
// one type, one check and one wording in the norm fit and the known-angle
// fit; each fit's own defaults; and the pipeline passing its nested options
// through (a determinacy threshold the CLI has no flag for reaches the fit).
#include <string>

#include <gtest/gtest.h>

#include "magcal/estimator_options.h"
#include "magcal/fit.h"
#include "magcal/pipeline.h"
#include "magcal/simulator.h"
#include "magcal/turntable_fit.h"
#include "fit_test_util.h"
#include "test_util.h"

namespace magcal {
namespace {

// Why `options` is invalid ("" when it is valid).
template <typename Options>
std::string Why(const Options& options) {
  std::string why;
  return options.IsValid(&why) ? std::string() : why;
}

// One invalid setting of the parts both fits share, and its wording.
struct SharedCase {
  const char* why;
  void (*set)(SolverControl& solver, DeterminacyOptions& determinacy,
              double& loss_scale);
};

TEST(EstimatorOptions, BothFitsCheckTheSharedPartsInOneWording) {
  EXPECT_EQ(Why(FitOptions()), "");
  EXPECT_EQ(Why(TurntableFitOptions()), "");
  const SharedCase cases[] = {
      {"solver: max_iterations must be at least 1",
       [](SolverControl& s, DeterminacyOptions&, double&) {
         s.max_iterations = 0;
       }},
      {"solver: tolerances must not be negative",
       [](SolverControl& s, DeterminacyOptions&, double&) {
         s.gradient_tolerance = -1e-15;
       }},
      {"solver: tolerances must not be negative",
       [](SolverControl& s, DeterminacyOptions&, double&) {
         s.parameter_tolerance = -1e-15;
       }},
      {"determinacy: min_information_ratio must be in [0, 1)",
       [](SolverControl&, DeterminacyOptions& d, double&) {
         d.min_information_ratio = 1.0;
       }},
      {"determinacy: max_design_std_ratio must be positive",
       [](SolverControl&, DeterminacyOptions& d, double&) {
         d.max_design_std_ratio = 0.0;
       }},
      {"loss_scale must be zero (default) or positive",
       [](SolverControl&, DeterminacyOptions&, double& l) { l = -1.0; }},
  };
  for (const SharedCase& c : cases) {
    FitOptions norm;
    TurntableFitOptions known;
    c.set(norm.solver, norm.determinacy, norm.loss_scale);
    c.set(known.solver, known.determinacy, known.loss_scale);
    EXPECT_EQ(Why(norm), c.why);
    EXPECT_EQ(Why(known), c.why);
  }
}

TEST(EstimatorOptions, EachFitKeepsItsOwnStoppingRules) {
  // The known-angle fit's reduced residuals converge to tighter tolerances
  // than the norm fit's; the determinacy thresholds are the same.
  const FitOptions norm;
  const TurntableFitOptions known;
  EXPECT_EQ(norm.solver.function_tolerance, 1e-12);
  EXPECT_EQ(known.solver.function_tolerance, 1e-14);
  EXPECT_EQ(known.solver.gradient_tolerance, 1e-16);
  EXPECT_EQ(norm.determinacy.max_design_std_ratio, known.determinacy.max_design_std_ratio);
  EXPECT_EQ(norm.determinacy.min_information_ratio, known.determinacy.min_information_ratio);
}

TEST(EstimatorOptions, ThePipelineReachesEveryFitOption) {
  // The paper's design: the norm fit's design ratio is near 1 there, so a
  // threshold below it, set through CalibrateOptions::fit, makes the fit
  // weak; the known-angle fit's, through CalibrateOptions::turntable, too.
  const Dataset data = SimulateTurntable(testing::SeedDesign(testing::NonDiagonalSensor()));
  CalibrateOptions options;
  options.method = CalibrationMethod::kAll;
  const CalibrateResults plain = Calibrate(data, options);
  ASSERT_TRUE(plain.fit.has_value() && plain.turntable.has_value());
  ASSERT_EQ(plain.fit->summary.status, FitStatus::kSuccess) << plain.fit->summary.message;
  ASSERT_EQ(plain.turntable->summary.status, TurntableFitStatus::kSuccess)
      << plain.turntable->summary.message;
  const double norm_ratio = plain.fit->summary.design_std_ratio;
  const double known_ratio = plain.turntable->summary.design_std_ratio;
  ASSERT_TRUE(norm_ratio > 0.0 && known_ratio > 0.0);

  options.fit.determinacy.max_design_std_ratio = 0.5 * norm_ratio;
  options.turntable.determinacy.max_design_std_ratio = 0.5 * known_ratio;
  const CalibrateResults strict = Calibrate(data, options);
  EXPECT_EQ(strict.fit->summary.status, FitStatus::kWeak) << strict.fit->summary.message;
  EXPECT_EQ(strict.turntable->summary.status, TurntableFitStatus::kWeak)
      << strict.turntable->summary.message;
}

}  // namespace
}  // namespace magcal
