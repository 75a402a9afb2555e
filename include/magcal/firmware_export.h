// A calibration in the form its consumer applies: PX4 and ArduPilot
// parameters, MATLAB magcal's A and b, a C header, a JSON file
// (docs/MATH.md section 9.1; each format's formula and source: docs/cli.md,
// "Firmware parameters"). magcal's B = M (b - o) becomes PX4's
// B = S (raw - offset) in gauss, ArduPilot's B = D (raw + OFS) in milligauss
// (OFS = -o), MATLAB's C = (D - b) A (A = M^T, b = o^T). A norm-only M is
// written in the symmetric gauge these consumers assume (M = Q P: ToGauge),
// which turns the calibrated field by Q^T; a known-angle M's fixture
// rotation is kept by MATLAB, the C header and the JSON, and dropped, with
// its size said, by PX4 and ArduPilot. Without a field magnitude the matrix
// is scaled to det = 1, so the field keeps the sensor's mean scale.
#ifndef MAGCAL_FIRMWARE_EXPORT_H_
#define MAGCAL_FIRMWARE_EXPORT_H_

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "magcal/calibration.h"
#include "magcal/units.h"
#include "magcal/warning.h"

namespace magcal {

enum class ExportFormat { kPx4, kArduPilot, kMatlab, kC, kJson };
// "px4", "ardupilot", "matlab", "c", "json".
const char* ToString(ExportFormat format);
// False (and *format untouched) for any other text.
bool ExportFormatFromString(const std::string& text, ExportFormat* format);

// The calibration to export and what it maps onto.
struct ExportInput {
  Calibration calibration;  // B = M (b - o), b in `units`
  FieldUnits units = FieldUnits::kRaw;  // the readings' units
  // The field magnitude M maps onto, in `units`, where it was given; with
  // field_given false, |B| = 1 (relative).
  double field_magnitude = 1.0;
  bool field_given = false;
  // M holds a rotation to the fixture (the known-angle fit), or with
  // rotation_to_accelerometer the magnetometer's into the accelerometer's
  // axes (the joint fit, imu_fit.h): kept where the format can, reported
  // where it cannot, with the level heading error it leaves where dip_deg
  // is given.
  bool keeps_rotation = false;
  bool rotation_to_accelerometer = false;
  double dip_deg = std::numeric_limits<double>::quiet_NaN();
  // The joint fit's accelerometer, written beside the magnetometer: PX4
  // CAL_ACC<instance>_{X,Y,Z}{OFF,SCALE}, ArduPilot INS_ACC[n]OFFS_* and
  // INS_ACC[n]SCAL_* (both a = scale (raw - offset) per axis, m/s^2),
  // MATLAB's A_acc and b_acc, the C header's magcal_accel_*, the JSON's
  // "accelerometer". The firmware take no cross-axis terms: they are left
  // out, with the tilt error that leaves in a warning (rotation_dropped).
  bool has_accelerometer = false;
  Calibration accelerometer;        // g = M_a (s a - o_a), a in its own units
  // The field that follows the battery's current (magcal/
  // current_compensation.h): b = W B + o + k I, k = current_per_amp in the
  // readings' units per A, `calibration` at zero current. PX4:
  // CAL_MAG<instance>_{X,Y,Z}COMP = -1000 k in gauss (G/kA) and
  // CAL_MAG_COMP_TYP 2 (battery 0); ArduPilot: COMPASS_MOT[n]_{X,Y,Z} =
  // -D k in mG/A and COMPASS_MOTCT 2; MATLAB k_current, the C header's
  // magcal_current_per_amp and the JSON's current_per_amp (k, the readings'
  // units per A: B = A (b - k I) + b0). k zero writes the firmwares' zeros
  // (a compass of a vehicle whose other compass is compensated: the
  // firmware's type applies to every compass).
  bool has_current_compensation = false;
  Eigen::Vector3d current_per_amp = Eigen::Vector3d::Zero();
  // The type written with it: PX4 CAL_MAG_COMP_TYP, ArduPilot COMPASS_MOTCT
  // (2: the battery's current; a stored type kept where k is 0).
  int current_compensation_type = 2;
  // A planar calibration (magcal/planar_fit.h; with keeps_rotation): M's
  // rotation onto the sensor's axes is what keeps the level field level;
  // the symmetric forms drop it, said with the level heading error it
  // leaves where dip_deg is given.
  bool planar = false;
  double accel_ms2_per_unit = 1.0;  // 9.80665 for readings in g
  // P: the accelerometer's readings as recorded into the axes the fit took
  // (P a, a signed permutation): the identity for readings of the specific
  // force in the body's axes, -I for an accelerometer that reports the
  // gravity vector (--accel-sign -1), a permutation for one mounted rotated
  // (--accel-axes). The MATLAB, C and JSON files hold the calibration of
  // the readings as recorded, M_a P (a - P^T o_a); PX4 and ArduPilot, whose
  // accelerometers report the specific force in axes of their own rotation
  // parameters, refuse any P but the identity.
  Eigen::Matrix3d accel_axes = Eigen::Matrix3d::Identity();
  // For the file's comments: the estimator and the data.
  std::string method;
  std::string source;
};

struct ExportOptions {
  ExportFormat format = ExportFormat::kJson;
  // The consumer's sensor slot: PX4 CAL_MAG<instance>_*, ArduPilot
  // COMPASS_*_X (0), COMPASS_*2_X (1), COMPASS_*3_X (2).
  int instance = 0;
  // PX4's QGroundControl file: the MAVLink system (vehicle) and component
  // ids of each line (1-255; QGroundControl loads a file onto the vehicle
  // whose ids it names).
  int system_id = 1;
  int component_id = 1;
  // The compass the slot is for (FindCompassSlot); 0: not known, nothing
  // written. PX4: CAL_MAG<instance>_ID and CAL_MAG<instance>_PRIO
  // (`priority`, where 0-100), as PX4's Magnetometer::ParametersSave
  // writes them. ArduPilot: COMPASS_DEV_ID[n] in a comment (the firmware
  // sets it on detection; the parameter is read-only).
  std::uint32_t device_id = 0;
  int priority = -1;
  // PX4: CAL_MAG<instance>_ROT (the mounting rotation, magcal/mounting.h)
  // where 0 or above; -1: not written.
  int rotation = -1;
};

struct ExportResult {
  std::string text;  // the file
  // The calibration the file encodes, in the consumer's units and gauge:
  // B_file = matrix (b_file - offset) with b_file = units_factor * b. Its
  // field is dropped_rotation^T times that of the input's M (scaled by
  // `scale` where no field was given): Apply(b) = dropped_rotation
  // B_file / (units_factor scale).
  Calibration calibration;
  double units_factor = 1.0;  // consumer units per input unit
  double scale = 1.0;         // det normalisation (1 with a field given)
  Eigen::Matrix3d dropped_rotation = Eigen::Matrix3d::Identity();
  double dropped_rotation_deg = 0.0;  // its angle
  // Where the values lie outside what the consumer accepts (PX4: a scale
  // that is not positive, offsets beyond 1.3 gauss; ArduPilot: the
  // calibrator's limits), and what the form loses: one sentence each.
  std::vector<Warning> warnings;
  bool within_limits = true;
  // With a dropped rotation to the accelerometer and the dip: the level
  // heading error it leaves, the largest over headings (deg).
  double dropped_heading_error_deg = 0.0;
  // With an accelerometer: what the file holds (the firmware's m/s^2 and
  // diagonal for PX4 and ArduPilot, M_a and o_a in the readings' units for
  // the others), and the largest tilt error the dropped cross-axis terms
  // leave (deg, over all attitudes).
  Calibration accelerometer;
  double accel_dropped_tilt_deg = 0.0;
};

// The highest sensor slot of a format: 3 for PX4 (CAL_MAG0-3), 2 for
// ArduPilot (three compasses); formats without slots take any (INT_MAX).
int MaxExportInstance(ExportFormat format);

// Where a firmware keeps the calibration of a compass, chosen as the
// firmware chooses it from the parameters stored on the vehicle (a log's,
// FlightLog::parameters; the last value of a name counts).
struct CompassSlot {
  int slot = -1;       // the sensor slot (ExportOptions::instance); -1: none
  bool by_id = false;  // a stored ID names the device
  // PX4's CAL_MAG<slot>_PRIO to write: the stored one where it is 0-100
  // (a slot bound by ID), else PX4's default for a new slot, 75 for an
  // external compass and 50 for an internal one (or one not known). -1
  // where the stored parameters are of a PX4 without it (CAL_MAGn_EN and no
  // CAL_MAGn_PRIO: before 1.12), and for ArduPilot, which keeps priorities
  // apart (COMPASS_PRIOn_ID).
  int priority = -1;
  // Why this slot (or why none), one sentence: "CAL_MAG2_ID holds device
  // 396825", "no CAL_MAGn_ID holds device 396825: the first free slot".
  std::string reason;
};
// PX4 (calibration::FindAvailableCalibrationIndex): the slot n whose
// CAL_MAGn_ID is `device_id`; else `preferred` (the series' instance) if
// its CAL_MAGn_ID is 0 or not stored; else the first such slot. ArduPilot
// 4.1 on: slot p where COMPASS_PRIO<p+1>_ID is the device (the firmware
// reorders its slots by priority at every boot, so that is where the
// compass is once the vehicle restarts; the reason says where the log's
// COMPASS_DEV_ID* put it until then); else, as PX4, by COMPASS_DEV_ID,
// COMPASS_DEV_ID2, COMPASS_DEV_ID3 (slots 0, 1, 2: COMPASS_OFS_*,
// COMPASS_OFS2_*, COMPASS_OFS3_*). A stored ID outside int32's and
// uint32's range matches nothing. A device_id of 0
// binds to no stored ID. `taken`: slots already given to other compasses of
// the run, not free. `external`: LogSeries::external. Formats without slots
// give slot 0.
CompassSlot FindCompassSlot(
    ExportFormat format,
    const std::vector<std::pair<std::string, double>>& parameters,
    std::uint32_t device_id, int preferred, const std::vector<int>& taken = {},
    int external = -1);

// ArduPilot: the slot the compass of `device_id` (MAG instance `instance`)
// had while the log ran, the one whose COMPASS_DEV_ID* holds the ID (the
// order of the log's boot; FindCompassSlot gives the slot after the next),
// else `instance`. Its COMPASS_DIA/ODI/SCALE and COMPASS_ORIENT applied to
// the logged field.
int ArduPilotSlotWhileLogging(
    const std::vector<std::pair<std::string, double>>& parameters,
    std::uint32_t device_id, int instance);

// One file of several compasses' exports of `format` (each rendered for
// its own slot): PX4's QGroundControl header once, then each file's lines
// (CAL_MAG_COMP_TYP, COMPASS_MOTCT, which apply to every compass, once);
// ArduPilot's files one after the other. Throws std::invalid_argument for
// more than one of the formats without slots (matlab, c, json: one
// calibration a file).
std::string JoinExports(ExportFormat format,
                        const std::vector<ExportResult>& exports);

// "+y+x-z" of a signed permutation P (ExportInput::accel_axes): row j's
// nonzero entry, its sign and axis (body x = +a_y here); "" for a matrix
// that is not one.
std::string AxesMappingText(const Eigen::Matrix3d& p);

// The file for `options.format`. Throws std::invalid_argument where the
// format needs units the input does not have (PX4 and ArduPilot need the
// readings in gauss, milligauss, uT or nT: kRaw is refused, naming --units),
// for an instance outside 0-3 (PX4) or 0-2 (ArduPilot), and for a matrix
// that is not finite with a positive determinant.
ExportResult ExportCalibration(const ExportInput& input,
                               const ExportOptions& options);

}  // namespace magcal

#endif  // MAGCAL_FIRMWARE_EXPORT_H_
