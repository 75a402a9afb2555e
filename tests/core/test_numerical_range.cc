// Numerical range of the closed form (issue 8, item 5, the part without the
// fit): offsets of 10x the field, near-spherical and strongly elliptical
// (1:5) sensors, raw counts up to 2^24. Noise-free data through the CSV text
// the program reads, so that %.17g and from_chars are part of the chain.
//
// The closed form's model is a diagonal sensor (docs/MATH.md section 2): with
// b = diag(s) B + o, in sweep k channel j != k turns with amplitude
// s_j |f_perp| about o_j, where f_perp is the field across the turntable
// axis (the same in every sweep). So o is recovered exactly, and
// eq 11 gives m_jj = min(s) / s_j exactly.
#include <cmath>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "magcal/closed_form.h"
#include "magcal/csv.h"
#include "magcal/simulator.h"
#include "test_util.h"

namespace magcal {
namespace {

using testing::EigenNear;

struct RangeCase {
  const char* name;
  Eigen::Vector3d scale;   // diag(W)
  Eigen::Vector3d offset;  // o
  // When nonzero: the largest |reading| lies in (counts_below / 2,
  // counts_below), so the case reaches the range it claims.
  double counts_below = 0.0;
  double field = 48.5;
};

void PrintTo(const RangeCase& c, std::ostream* os) { *os << c.name; }

class ClosedFormRange
    : public ::testing::TestWithParam<std::tuple<RangeCase, ClosedFormMethod>> {};

TEST_P(ClosedFormRange, NoiseFreeRecoveryIsExact) {
  const RangeCase& c = std::get<0>(GetParam());
  const ClosedFormMethod method = std::get<1>(GetParam());
  SimulatorOptions o;
  o.sensor.w = c.scale.asDiagonal();
  o.sensor.offset = c.offset;
  o.field.magnitude = c.field;
  o.field.inclination_deg = 61.37;
  o.step_deg = 2.5;  // 144 steps per whole turn, no repeated end point
  o.samples_per_step = 1;
  o.keep_samples = true;
  std::stringstream csv;
  WriteSamplesCsv(csv, SimulateTurntable(o).samples);
  const Dataset data = ReadCsv(csv, c.name);

  if (c.counts_below > 0.0) {
    double largest = 0.0;
    for (const Step& s : data.steps) {
      largest = std::max(largest, s.mean.cwiseAbs().maxCoeff());
    }
    EXPECT_LT(largest, c.counts_below);
    EXPECT_GT(largest, c.counts_below / 2);
  }

  const ClosedFormResult r = ComputeClosedForm(data, method);
  ASSERT_TRUE(r.IsSolutionUsable()) << r.message;
  // 1e-9 relative: EigenNear is relative above 1 in magnitude, and the
  // offsets are compared in units of their own size.
  const double o_size = c.offset.cwiseAbs().maxCoeff();
  EXPECT_TRUE(EigenNear(Eigen::Vector3d(r.calibration.offset / o_size),
                        Eigen::Vector3d(c.offset / o_size), 1e-9));
  EXPECT_TRUE(EigenNear(r.multiplicative,
                        Eigen::Vector3d(c.scale.cwiseInverse() * c.scale.minCoeff()),
                        1e-9));
  // The calibrated field has the magnitude 1 (no field given: relative, as
  // every estimator's) at every step.
  for (std::size_t i = 0; i < data.steps.size(); i += 37) {
    const Eigen::Vector3d b = r.calibration.Apply(data.steps[i].mean);
    EXPECT_NEAR(b.norm(), 1.0, 1e-9) << i;
  }
}

const RangeCase kRangeCases[] = {
    // Offsets of about 10x the field (48.5): hard iron dominates.
    {"offset_10x_field", Eigen::Vector3d(1.0731, 0.9418, 1.1123),
     Eigen::Vector3d(487.31, -512.87, 431.66)},
    // Near-spherical: scale factors equal to 1e-6.
    {"near_spherical", Eigen::Vector3d(1.0000013, 0.9999991, 1.0000004),
     Eigen::Vector3d(3.719, -1.284, 0.4517)},
    // Strongly elliptical: axis ratio 1:5.
    {"elliptical_1_to_5", Eigen::Vector3d(0.4127, 2.0635, 1.3391),
     Eigen::Vector3d(-7.93, 12.41, 2.07)},
    // Raw counts up to 2^24 = 16777216: ~1.2e5 counts/uT and offsets of
    // ~8e6 counts; the largest reading is 8.87e6 + 1.5589e5 * 48.5 =
    // 1.643e7 < 2^24.
    {"counts_2_pow_24", Eigen::Vector3d(1.2347e5, 0.9713e5, 1.5589e5),
     Eigen::Vector3d(7.93e6, -8.41e6, 8.87e6), 16777216.0},
    // 1:5 in counts, with the offset of channel x 5x its field amplitude
    // (7.5e6 against 3.1e4 * 48.5 = 1.5e6) and readings up to 1.5e7.
    {"elliptical_offset_counts", Eigen::Vector3d(3.1e4, 1.55e5, 7.7e4),
     Eigen::Vector3d(7.5e6, -3.1e6, 5.2e6), 16777216.0},
};

INSTANTIATE_TEST_SUITE_P(
    Hostile, ClosedFormRange,
    ::testing::Combine(::testing::ValuesIn(kRangeCases),
                       ::testing::Values(ClosedFormMethod::kLiteral,
                                         ClosedFormMethod::kSineFit)),
    [](const auto& info) {
      return std::string(std::get<0>(info.param).name) + "_" +
             ToString(std::get<1>(info.param));
    });

}  // namespace
}  // namespace magcal
