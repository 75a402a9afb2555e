// The joint fit's uncertainty (parts.h): the standard errors of the
// rotation between the sensors, and the heading error a covariance predicts.
#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "estimators/imu/parts.h"
#include "magcal/units.h"

namespace magcal::internal {
namespace {

// The alignment's rotation vector (deg) of the magnetometer matrix W_m.
Eigen::Vector3d AlignmentOf(const Eigen::Matrix<double, 9, 1>& wm) {
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> w =
      Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(wm.data());
  return RotationVectorOfAlignment(MisalignmentRotation(w.inverse()));
}

}  // namespace

Eigen::Vector3d RotationVectorOfAlignment(const Eigen::Matrix3d& rotation) {
  const Eigen::AngleAxisd aa(rotation);
  return aa.angle() * kRadToDeg * aa.axis();
}

Eigen::Matrix3d AlignmentCovariance(const ImuParameters& p,
                                    const Eigen::MatrixXd& c) {
  const Eigen::Matrix<double, 9, 1> wm =
      Eigen::Map<const Eigen::Matrix<double, 9, 1>>(p.wm.data());
  const double h = 1e-6 * wm.norm() / 3.0;
  Eigen::Matrix<double, 3, 9> jac;
  for (int k = 0; k < 9; ++k) {
    Eigen::Matrix<double, 9, 1> up = wm, down = wm;
    up(k) += h;
    down(k) -= h;
    jac.col(k) = (AlignmentOf(up) - AlignmentOf(down)) / (2.0 * h);
  }
  const Eigen::Matrix<double, 9, 9> cw = c.block<9, 9>(kWmIndex, kWmIndex);
  return jac * cw * jac.transpose();
}

namespace {

// The calibration's parameters as one vector: W_a (6), o_a, W_m (9), o_m,
// the order of the information's first 21 columns.
constexpr int kThetaSize = 21;
using Theta = Eigen::Matrix<double, kThetaSize, 1>;

Theta ThetaOf(const ImuParameters& p) {
  Theta t;
  for (int k = 0; k < 6; ++k) t(k) = p.wa[k];
  for (int k = 0; k < 3; ++k) t(6 + k) = p.oa[k];
  for (int k = 0; k < 9; ++k) t(9 + k) = p.wm[k];
  for (int k = 0; k < 3; ++k) t(18 + k) = p.om[k];
  return t;
}

// The two calibrations of parameters t.
void CalibrationsOf(const Theta& t, Calibration* accelerometer,
                    Calibration* magnetometer) {
  ImuParameters p;
  for (int k = 0; k < 6; ++k) p.wa[k] = t(k);
  for (int k = 0; k < 9; ++k) p.wm[k] = t(9 + k);
  accelerometer->matrix = p.Wa().inverse();
  accelerometer->offset = t.segment<3>(6);
  magnetometer->matrix = p.Wm().inverse();
  magnetometer->offset = t.segment<3>(18);
}

// The attitude (world to body) of a level vehicle whose x axis points at
// heading psi (deg, east of north; the world's y points west).
Eigen::Matrix3d LevelAttitude(double psi_deg) {
  const double psi = psi_deg * kDegToRad;
  Eigen::Matrix3d body_in_world;  // columns: the body's axes in the world
  body_in_world.col(0) = Eigen::Vector3d(std::cos(psi), -std::sin(psi), 0.0);
  body_in_world.col(2) = Eigen::Vector3d::UnitZ();
  body_in_world.col(1) = body_in_world.col(2).cross(body_in_world.col(0));
  return body_in_world.transpose();
}

// d/dtheta of the azimuth of the body axis `axis` computed from readings
// a, b (central differences); the heading's for the body's x.
Theta AzimuthGradient(const Theta& theta, const Theta& step,
                      const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                      const Eigen::Vector3d& axis) {
  Theta g;
  for (int k = 0; k < kThetaSize; ++k) {
    Theta up = theta, down = theta;
    up(k) += step(k);
    down(k) -= step(k);
    Calibration acc_up, mag_up, acc_down, mag_down;
    CalibrationsOf(up, &acc_up, &mag_up);
    CalibrationsOf(down, &acc_down, &mag_down);
    double d = AxisDirectionOf(acc_up, mag_up, a, b, axis).azimuth_deg -
               AxisDirectionOf(acc_down, mag_down, a, b, axis).azimuth_deg;
    d -= 360.0 * std::round(d / 360.0);
    g(k) = d / (2.0 * step(k));
  }
  return g;
}

// The differentiation steps of theta: 1e-6 of each block's scale.
Theta StepOf(const Theta& theta, double gravity, double field) {
  Theta step;
  step.segment<6>(0).setConstant(1e-6 * theta.segment<6>(0).norm());
  step.segment<3>(6).setConstant(1e-6 * gravity);
  step.segment<9>(9).setConstant(1e-6 * theta.segment<9>(9).norm());
  step.segment<3>(18).setConstant(1e-6 * field);
  return step;
}

}  // namespace

// The heading error the covariance c predicts for a level vehicle at every
// whole degree of heading, sigma^2 = g^T C g with g the heading's gradient
// over the calibration's parameters at the model's readings.
void PredictHeadingError(const ImuParameters& p, const Eigen::MatrixXd& c,
                         double gravity, double field, double* rms_deg,
                         double* max_deg, std::vector<double>* by_heading) {
  const Theta theta = ThetaOf(p);
  const Eigen::Matrix<double, kThetaSize, kThetaSize> cov =
      c.topLeftCorner(kThetaSize, kThetaSize);
  const Theta step = StepOf(theta, gravity, field);
  const Eigen::Vector3d m_w =
      field * Eigen::Vector3d(std::cos(p.dip), 0.0, -std::sin(p.dip));
  const Eigen::Vector3d oa(p.oa[0], p.oa[1], p.oa[2]),
      om(p.om[0], p.om[1], p.om[2]);
  double sum = 0.0, largest = 0.0;
  if (by_heading != nullptr) by_heading->clear();
  for (int psi = 0; psi < 360; ++psi) {
    const Eigen::Matrix3d att = LevelAttitude(psi);
    const Eigen::Vector3d a =
        p.Wa() * (att * Eigen::Vector3d(0.0, 0.0, gravity)) + oa;
    const Eigen::Vector3d b = p.Wm() * (att * m_w) + om;
    const Theta g =
        AzimuthGradient(theta, step, a, b, Eigen::Vector3d::UnitX());
    const double variance = g.dot(cov * g);
    if (by_heading != nullptr) by_heading->push_back(std::sqrt(variance));
    sum += variance;
    largest = std::max(largest, std::sqrt(variance));
  }
  *rms_deg = std::sqrt(sum / 360.0);
  *max_deg = largest;
}

std::vector<double> PredictAzimuthErrors(const ImuParameters& p,
                                         const Eigen::MatrixXd& c,
                                         double gravity, double field,
                                         const Eigen::Vector3d& axis,
                                         bool fitted_axis) {
  const Theta theta = ThetaOf(p);
  const Theta step = StepOf(theta, gravity, field);
  // The parameters the azimuth depends on: the calibration's 21 and, for
  // the fitted pointing axis, its two tilts (columns 22 and 23 of c).
  const bool tilts = fitted_axis && p.Pointed();
  std::vector<int> index(kThetaSize);
  for (int k = 0; k < kThetaSize; ++k) index[k] = k;
  if (tilts) {
    index.push_back(kCalibrationParameters);
    index.push_back(kCalibrationParameters + 1);
  }
  const int n = static_cast<int>(index.size());
  Eigen::MatrixXd cov(n, n);
  for (int r = 0; r < n; ++r) {
    for (int k = 0; k < n; ++k) cov(r, k) = c(index[r], index[k]);
  }
  Calibration accelerometer, magnetometer;
  CalibrationsOf(theta, &accelerometer, &magnetometer);
  std::vector<double> out;
  for (std::size_t i = 0; i < p.attitude.size(); ++i) {
    Eigen::Vector3d a, b;
    ImuModel(p, i, gravity, field, &a, &b);
    Eigen::VectorXd g(n);
    g.head<kThetaSize>() = AzimuthGradient(theta, step, a, b, axis);
    for (int k = 0; tilts && k < 2; ++k) {
      // d/dtilt_k of the azimuth of Exp(tilt . e) n (central differences).
      constexpr double kStep = 1e-7;
      ImuParameters up = p, down = p;
      up.tilt[k] += kStep;
      down.tilt[k] -= kStep;
      double d =
          AxisDirectionOf(accelerometer, magnetometer, a, b, up.PointingAxis())
              .azimuth_deg -
          AxisDirectionOf(accelerometer, magnetometer, a, b,
                          down.PointingAxis())
              .azimuth_deg;
      d -= 360.0 * std::round(d / 360.0);
      g(kThetaSize + k) = d / (2.0 * kStep);
    }
    out.push_back(std::sqrt(g.dot(cov * g)));
  }
  return out;
}

}  // namespace magcal::internal
