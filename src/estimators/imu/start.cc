// The start of the joint fit (parts.h): each sensor's norm fit, the rotation
// between their frames and the dip from the dot products of gravity and the
// field, and each pose's attitude from its two directions.
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "estimators/common/solver.h"
#include "estimators/imu/parts.h"
#include "magcal/fit.h"
#include "magcal/sweep_data.h"

namespace magcal::internal {
namespace {

// The norm fit of one sensor's readings onto `magnitude`; false, with the
// reason, where it gives no calibration.
bool NormFit(const std::vector<Eigen::Vector3d>& readings, double magnitude,
             const char* sensor, Calibration* out, std::string* why) {
  Dataset data;
  data.kind = DataKind::kFreeRotation;
  data.source = sensor;
  for (const Eigen::Vector3d& r : readings) {
    Sample s;
    s.b = r;
    data.samples.push_back(s);
  }
  FitOptions o;
  o.field_magnitude = magnitude;
  o.bias_correction = BiasCorrection::kNone;
  const FitResult f = FitCalibration(data, o);
  if (!f.IsSolutionUsable()) {
    *why = std::string("the ") + sensor + "'s norm fit failed (" +
           ToString(f.summary.status) + "): " + f.summary.message;
    return false;
  }
  *out = f.calibration;
  return true;
}

// u . (R v) = s for every pose: the dot product of gravity and the field,
// the same in every pose, fixes the rotation R between the two frames.
struct DotCost {
  DotCost(const Eigen::Vector3d& u, const Eigen::Vector3d& v) : u_(u), v_(v) {}
  template <typename T>
  bool operator()(const T* rot, const T* s, T* r) const {
    const T v[3] = {T(v_(0)), T(v_(1)), T(v_(2))};
    T rv[3];
    ceres::AngleAxisRotatePoint(rot, v, rv);
    r[0] = T(u_(0)) * rv[0] + T(u_(1)) * rv[1] + T(u_(2)) * rv[2] - s[0];
    return true;
  }
  Eigen::Vector3d u_, v_;
};

// The rotation R (magnetometer frame to body) and s = -sin(dip) from the
// unit directions u_i (up) and v_i (the field).
bool DotAlignment(const std::vector<Eigen::Vector3d>& u,
                  const std::vector<Eigen::Vector3d>& v,
                  Eigen::Matrix3d* rotation, double* s, std::string* why) {
  double rot[3] = {0.0, 0.0, 0.0};
  double dot = 0.0;
  for (std::size_t i = 0; i < u.size(); ++i)
    dot += u[i].dot(v[i]) / static_cast<double>(u.size());
  ceres::Problem problem;
  for (std::size_t i = 0; i < u.size(); ++i) {
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<DotCost, 1, 3, 1>(
                                 new DotCost(u[i], v[i])),
                             nullptr, rot, &dot);
  }
  ceres::Solver::Options options =
      SolverOptionsOf(SolverControl{100, 1e-14, 1e-16, 1e-14});
  options.linear_solver_type = ceres::DENSE_QR;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  if (!summary.IsSolutionUsable() || !(std::abs(dot) < 1.0)) {
    *why =
        "the alignment of the two sensors' frames failed: " + summary.message;
    return false;
  }
  ceres::AngleAxisToRotationMatrix(rot,
                                   rotation->data());  // column-major, as Eigen
  *s = dot;
  return true;
}

// The rotation (world to body) taking up_w to u and the field's world
// direction m_w into the plane of u and f (TRIAD: up exact).
Eigen::Matrix3d Triad(const Eigen::Vector3d& u, const Eigen::Vector3d& f,
                      const Eigen::Vector3d& m_w) {
  const Eigen::Vector3d up_w(0.0, 0.0, 1.0);
  Eigen::Matrix3d body, world;
  body.col(0) = u.normalized();
  body.col(1) = u.cross(f).normalized();
  body.col(2) = body.col(0).cross(body.col(1));
  world.col(0) = up_w;
  world.col(1) = up_w.cross(m_w).normalized();
  world.col(2) = world.col(0).cross(world.col(1));
  return body * world.transpose();
}

}  // namespace

Eigen::Matrix3d ImuParameters::Wa() const {
  Eigen::Matrix3d w;
  w << wa[0], wa[1], wa[2], 0.0, wa[3], wa[4], 0.0, 0.0, wa[5];
  return w;
}

Eigen::Matrix3d ImuParameters::Wm() const {
  return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(
      wm.data());
}

void ImuParameters::SetMatrices(const Eigen::Matrix3d& w_a,
                                const Eigen::Matrix3d& w_m) {
  wa = {w_a(0, 0), w_a(0, 1), w_a(0, 2), w_a(1, 1), w_a(1, 2), w_a(2, 2)};
  Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(wm.data()) = w_m;
}

void ImuParameters::AddAttitude(const Eigen::Matrix3d& rotation) {
  std::array<double, 3> aa{};
  ceres::RotationMatrixToAngleAxis(rotation.data(),
                                   aa.data());  // column-major, as Eigen
  attitude.push_back(aa);
}

namespace {

Eigen::Matrix3d Exp(const Eigen::Vector3d& v) {
  Eigen::Matrix3d r;
  ceres::AngleAxisToRotationMatrix(v.data(), r.data());  // column-major
  return r;
}

Eigen::Vector3d Log(const Eigen::Matrix3d& r) {
  Eigen::Vector3d v;
  ceres::RotationMatrixToAngleAxis(r.data(), v.data());
  return v;
}

}  // namespace

Eigen::Matrix3d ImuParameters::Attitude(std::size_t i) const {
  if (!Pointed() || anchor[i] < 0) {
    return Exp(Eigen::Vector3d(attitude[i][0], attitude[i][1], attitude[i][2]));
  }
  const std::array<double, 3>& d =
      attitude[static_cast<std::size_t>(anchor[i])];
  const double theta =
      static_cast<std::size_t>(anchor[i]) == i ? 0.0 : attitude[i][0];
  const Eigen::Matrix3d a = Exp(tilt[0] * e1 + tilt[1] * e2);
  return a * Exp(-theta * n) *
         Exp(Eigen::Vector3d(d[0], d[1], d[2])).transpose();
}

Eigen::Vector3d ImuParameters::PointingAxis() const {
  return Exp(tilt[0] * e1 + tilt[1] * e2) * n;
}

Eigen::Vector3d ImuParameters::Target(std::size_t first) const {
  const std::array<double, 3>& d = attitude[first];
  return Exp(Eigen::Vector3d(d[0], d[1], d[2])) * n;
}

void ImuParameters::Point(const Eigen::Vector3d& nominal,
                          const Eigen::Vector3d& u,
                          const std::vector<std::vector<std::size_t>>& groups) {
  std::vector<Eigen::Matrix3d> r;
  for (std::size_t i = 0; i < attitude.size(); ++i) r.push_back(Attitude(i));
  n = nominal.normalized();
  e1 = n.unitOrthogonal();
  e2 = n.cross(e1);
  // The rotation about n x u taking n to u.
  const Eigen::Vector3d cross = n.cross(u);
  const double angle = std::atan2(cross.norm(), n.dot(u));
  const Eigen::Vector3d alpha =
      cross.norm() > 0.0 ? Eigen::Vector3d(angle * cross.normalized())
                         : Eigen::Vector3d::Zero();
  tilt = {alpha.dot(e1), alpha.dot(e2)};
  const Eigen::Matrix3d a = Exp(tilt[0] * e1 + tilt[1] * e2);
  anchor.assign(attitude.size(), -1);
  for (const std::vector<std::size_t>& g : groups) {
    const std::size_t first = g.front();
    // R_first = A D^T.
    const Eigen::Matrix3d d = r[first].transpose() * a;
    const Eigen::Vector3d dv = Log(d);
    attitude[first] = {dv(0), dv(1), dv(2)};
    for (std::size_t i : g) {
      anchor[i] = static_cast<long>(first);
      if (i == first) continue;
      // Rot_n(theta) = D^T R_i^T A, nearly.
      const Eigen::Matrix3d m = d.transpose() * r[i].transpose() * a;
      const Eigen::Vector3d me1 = m * e1;
      attitude[i] = {std::atan2(e2.dot(me1), e1.dot(me1)), 0.0, 0.0};
    }
  }
}

std::vector<double*> ImuParameters::Blocks() {
  std::vector<double*> blocks = {wa.data(), oa.data(), wm.data(), om.data(),
                                 &dip};
  if (Pointed()) blocks.push_back(tilt.data());
  for (std::array<double, 3>& aa : attitude) blocks.push_back(aa.data());
  return blocks;
}

int ImuParameters::PoseBlockSize(std::size_t i) const {
  return Pointed() && anchor[i] >= 0 && static_cast<std::size_t>(anchor[i]) != i
             ? 1
             : 3;
}

int ImuParameters::Columns() const {
  int c = kCalibrationParameters + (Pointed() ? 2 : 0);
  for (std::size_t i = 0; i < attitude.size(); ++i) c += PoseBlockSize(i);
  return c;
}

Eigen::Vector3d PointingAxisOf(
    const std::vector<Eigen::Matrix3d>& attitudes,
    const std::vector<std::vector<std::size_t>>& groups,
    const Eigen::Vector3d& nominal, bool* varies) {
  Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
  for (const std::vector<std::size_t>& g : groups) {
    if (g.size() < 2) continue;
    Eigen::Matrix3d mean = Eigen::Matrix3d::Zero();
    for (std::size_t i : g)
      mean += attitudes[i] / static_cast<double>(g.size());
    for (std::size_t i : g) {
      const Eigen::Matrix3d d = attitudes[i] - mean;
      s += d * d.transpose();
    }
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(s);
  // Rolled about one axis, one eigenvalue is near zero and the other two
  // are not; attitudes that do not vary leave all three near zero.
  *varies = eig.eigenvalues()(1) > 1e-12 * std::max(1.0, eig.eigenvalues()(2));
  if (!*varies) return nominal.normalized();
  const Eigen::Vector3d axis = eig.eigenvectors().col(0);
  return axis.dot(nominal) < 0.0 ? Eigen::Vector3d(-axis) : axis;
}

void AddPoseResiduals(const std::vector<ImuPose>& poses, double gravity,
                      double field, double sigma_a, double sigma_m,
                      ImuParameters* p, ceres::Problem* problem) {
  for (std::size_t i = 0; i < poses.size(); ++i) {
    if (!p->Pointed() || p->anchor[i] < 0) {
      problem->AddResidualBlock(
          new ceres::AutoDiffCostFunction<ImuPoseCost, 6, 6, 3, 9, 3, 1, 3>(
              new ImuPoseCost(poses[i], gravity, field, sigma_a, sigma_m)),
          nullptr, p->wa.data(), p->oa.data(), p->wm.data(), p->om.data(),
          &p->dip, p->attitude[i].data());
      continue;
    }
    const std::size_t first = static_cast<std::size_t>(p->anchor[i]);
    auto* cost =
        new PointedPoseCost(poses[i], gravity, field, sigma_a, sigma_m, *p);
    if (first == i) {
      problem->AddResidualBlock(
          new ceres::AutoDiffCostFunction<PointedPoseCost, 6, 6, 3, 9, 3, 1, 2,
                                          3>(cost),
          nullptr, p->wa.data(), p->oa.data(), p->wm.data(), p->om.data(),
          &p->dip, p->tilt.data(), p->attitude[first].data());
    } else {
      problem->AddResidualBlock(
          new ceres::AutoDiffCostFunction<PointedPoseCost, 6, 6, 3, 9, 3, 1, 2,
                                          3, 1>(cost),
          nullptr, p->wa.data(), p->oa.data(), p->wm.data(), p->om.data(),
          &p->dip, p->tilt.data(), p->attitude[first].data(),
          p->attitude[i].data());
    }
  }
}

bool ImuStart(const std::vector<ImuPose>& poses, const ImuFitOptions& options,
              ImuParameters* p, std::string* why) {
  const double field =
      options.field_magnitude > 0.0 ? options.field_magnitude : 1.0;
  std::vector<Eigen::Vector3d> a, b;
  for (const ImuPose& q : poses) {
    a.push_back(q.a);
    b.push_back(q.b);
  }
  Calibration acc, mag;
  if (!NormFit(a, options.gravity, "accelerometer", &acc, why) ||
      !NormFit(b, field, "magnetometer", &mag, why)) {
    return false;
  }
  std::vector<Eigen::Vector3d> u, v;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    u.push_back(acc.Apply(a[i]).normalized());
    v.push_back(mag.Apply(b[i]).normalized());
  }
  Eigen::Matrix3d rotation;
  double s = 0.0;
  if (!DotAlignment(u, v, &rotation, &s, why)) return false;
  p->SetMatrices(acc.matrix.inverse(), (rotation * mag.matrix).inverse());
  for (int j = 0; j < 3; ++j) {
    p->oa[j] = acc.offset(j);
    p->om[j] = mag.offset(j);
  }
  p->dip = std::asin(-s);
  const Eigen::Vector3d m_w(std::cos(p->dip), 0.0, -std::sin(p->dip));
  p->attitude.clear();
  for (std::size_t i = 0; i < poses.size(); ++i) {
    p->AddAttitude(Triad(u[i], rotation * v[i], m_w));
  }
  return true;
}

void ImuModel(const ImuParameters& p, std::size_t i, double gravity,
              double field, Eigen::Vector3d* a, Eigen::Vector3d* b) {
  const Eigen::Matrix3d r = p.Attitude(i);
  const Eigen::Vector3d up = r * Eigen::Vector3d(0.0, 0.0, gravity);
  const Eigen::Vector3d m =
      r * (field * Eigen::Vector3d(std::cos(p.dip), 0.0, -std::sin(p.dip)));
  *a = p.Wa() * up + Eigen::Vector3d(p.oa[0], p.oa[1], p.oa[2]);
  *b = p.Wm() * m + Eigen::Vector3d(p.om[0], p.om[1], p.om[2]);
}

}  // namespace magcal::internal
