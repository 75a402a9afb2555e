// The mounting rotation of a compass (issue 31 item 3): which of a
// firmware's discrete sensor rotations (PX4 CAL_MAGn_ROT, ArduPilot
// COMPASS_ORIENT) turns the calibrated field into the body axes the
// accelerometer gives, found from the dip. At every attitude the field's
// angle below the horizontal (the dip, asin(B . down / |B|)) is the local
// inclination; a compass mounted rotated calibrates to as good a sphere,
// and its dip then varies with the attitude. Both firmwares' tables map a
// sensor's axes into the body's, v_body = Rz(yaw) Ry(pitch) Rx(roll)
// v_sensor (PX4 get_rot_matrix of src/lib/conversion/rotation.h; ArduPilot
// Vector3::rotate of AP_Math, its entry 38 the explicit matrix there).
#ifndef MAGCAL_MOUNTING_H_
#define MAGCAL_MOUNTING_H_

#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

namespace magcal {

// One entry of a firmware's rotation enum.
struct SensorRotation {
  int id = 0;        // the parameter's value (CAL_MAGn_ROT, COMPASS_ORIENT)
  std::string name;  // "ROTATION_ROLL_180_YAW_90"
  double roll_deg = 0.0, pitch_deg = 0.0, yaw_deg = 0.0;
  Eigen::Matrix3d matrix =
      Eigen::Matrix3d::Identity();  // v_body = matrix v_sensor
};

// PX4's enum Rotation, 0 ROTATION_NONE to 47 ROTATION_ROLL_270_YAW_315, each
// matrix from its (roll, pitch, yaw) of rot_lookup.
const std::vector<SensorRotation>& Px4Rotations();
// ArduPilot's enum Rotation, 0 ROTATION_NONE to 41 ROTATION_PITCH_7 (100,
// custom, is not a fixed rotation and not listed).
const std::vector<SensorRotation>& ArduPilotRotations();

struct MountingOptions {
  // The local inclination (deg, positive down), from the World Magnetic
  // Model; NaN: unknown, and each rotation is scored by the spread of its
  // dip about its own mean instead.
  double inclination_deg = std::numeric_limits<double>::quiet_NaN();
  // What makes the answer determined: the best rotation's dip RMS at most
  // `max_best_rms_deg`, and the next distinct rotation's at least
  // `min_margin` times it and at least `min_second_rms_deg` (a real
  // calibration leaves dip errors of a fraction of a degree: a rotation
  // the attitudes move the dip by less is not told apart from them).
  double max_best_rms_deg = 2.0;
  double min_margin = 2.0;
  double min_second_rms_deg = 2.5;
  std::size_t min_samples = 10;
};

// One candidate rotation, scored.
struct RotationScore {
  int id = 0;
  std::string name;
  // Other ids of the table with the same matrix (PX4 26 and 14 are one).
  std::vector<int> same_as;
  double dip_rms_deg = 0.0;   // RMS of dip - reference over the samples
  double dip_mean_deg = 0.0;  // mean dip under this rotation
};

enum class MountingStatus {
  kDetermined,      // the best rotation fits and stands apart
  kTooFewSamples,   // fewer than min_samples pairs
  kNoRotationFits,  // even the best leaves a dip RMS above max_best_rms_deg
  kAmbiguous,       // the next distinct rotation fits about as well (the
                    // attitudes do not tell them apart, e.g. always level)
};
// "determined", "too_few_samples", "no_rotation_fits", "ambiguous".
const char* ToString(MountingStatus status);

struct MountingCheck {
  MountingStatus status = MountingStatus::kTooFewSamples;
  std::string reason;  // one sentence; for kDetermined, what was found
  // Sorted best first, one entry a distinct matrix; empty with too few
  // samples.
  std::vector<RotationScore> scores;
  std::size_t samples = 0;
  bool against_inclination = false;  // scored against options.inclination_deg
  // The best over the second's RMS (the margin; infinite where the best is
  // exact).
  double margin = 0.0;
  // The attitudes' tilt: the largest angle between any sample's down and
  // their mean down (deg). Near 0 (always level), rotations about the
  // vertical are not told apart.
  double tilt_range_deg = 0.0;
};

// Scores every rotation of `table` on the pairs (field[i], down[i]): the
// calibrated field in the sensor's axes (the firmware's own form, before
// its rotation) and the unit down vector in the body's (the accelerometer's
// specific force negated and normalised, in the body axes). Pairs with a
// zero or non-finite vector are skipped.
MountingCheck CheckMountingRotation(const std::vector<Eigen::Vector3d>& field,
                                    const std::vector<Eigen::Vector3d>& down,
                                    const std::vector<SensorRotation>& table,
                                    const MountingOptions& options = {});

}  // namespace magcal

#endif  // MAGCAL_MOUNTING_H_
