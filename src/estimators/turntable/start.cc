// The closed-form start of the known-angle fit (ComputeTurntableStart,
// magcal/turntable_fit.h): the sweeps' phases from the homogeneous phase
// system, f_p W from them, then the split into axial and perpendicular field.
#include <Eigen/QR>
#include <Eigen/SVD>
#include <array>
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "magcal/turntable_fit.h"

namespace magcal {
namespace {

// The sweeps present: their sine-fit constants by axis, their axes in order,
// and each axis's slot i among the unknowns (cos psi_k, sin psi_k) at 2 i.
struct StartSweeps {
  std::array<const SweepConstants*, 3> by_axis = {nullptr, nullptr, nullptr};
  std::vector<int> present;
  std::array<int, 3> slot = {-1, -1, -1};
};

StartSweeps IndexSweeps(const std::vector<SweepConstants>& sweeps) {
  StartSweeps s;
  for (const SweepConstants& c : sweeps) {
    if (c.sweep == Sweep::kNone) continue;
    s.by_axis[SweepIndex(c.sweep)] = &c;
  }
  for (int k = 0; k < 3; ++k) {
    if (s.by_axis[k]) s.present.push_back(k);
  }
  for (int i = 0; i < static_cast<int>(s.present.size()); ++i) {
    s.slot[s.present[i]] = i;
  }
  return s;
}

// Column j of f_p W from sweep k (constants s), as a 3 x 2 map of
// (cos psi_k, sin psi_k): f_p W_p = u c - v s, f_p W_q = -u s - v c.
Eigen::Matrix<double, 3, 2> ColumnMap(const SweepConstants& s, int k, int j) {
  Eigen::Matrix<double, 3, 2> a;
  if (j == (k + 1) % 3) {
    a.col(0) = s.cos_coefficient;
    a.col(1) = -s.sin_coefficient;
  } else {
    a.col(0) = -s.sin_coefficient;
    a.col(1) = -s.cos_coefficient;
  }
  return a;
}

// The homogeneous phase system (header): the two copies of each column of
// f_p W seen in two sweeps, equated; 3 rows per such column.
Eigen::MatrixXd PhaseSystem(const StartSweeps& s) {
  const int n = static_cast<int>(s.present.size());
  std::vector<Eigen::Matrix<double, 3, Eigen::Dynamic>> rows;
  for (int j = 0; j < 3; ++j) {
    const int k1 = (j + 2) % 3, k2 = (j + 1) % 3;  // j = p of k1, q of k2
    if (s.slot[k1] < 0 || s.slot[k2] < 0) continue;
    Eigen::Matrix<double, 3, Eigen::Dynamic> block =
        Eigen::Matrix<double, 3, Eigen::Dynamic>::Zero(3, 2 * n);
    block.middleCols<2>(2 * s.slot[k1]) = ColumnMap(*s.by_axis[k1], k1, j);
    block.middleCols<2>(2 * s.slot[k2]) = -ColumnMap(*s.by_axis[k2], k2, j);
    rows.push_back(block);
  }
  Eigen::MatrixXd a(3 * rows.size(), 2 * n);
  for (std::size_t i = 0; i < rows.size(); ++i)
    a.middleRows<3>(3 * i) = rows[i];
  return a;
}

// (cos psi_k, sin psi_k) of every sweep: the smallest right singular vector
// of the phase system `a`, each pair scaled to unit length; r's
// phase_residual. False, with r's status and message, when nothing turns or
// a sweep's phase is undetermined.
bool SolvePhases(const StartSweeps& s, const Eigen::MatrixXd& a,
                 TurntableStart* r, Eigen::VectorXd* x) {
  const int n = static_cast<int>(s.present.size());
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::VectorXd sv = svd.singularValues();
  if (!(sv(0) > 0.0)) {
    r->status = TurntableFitStatus::kStartFailed;
    r->message = "the sweeps' sine coefficients are all zero: nothing turns";
    return false;
  }
  r->phase_residual = a.rows() >= a.cols() ? sv(sv.size() - 1) / sv(0) : 0.0;
  *x = svd.matrixV().col(2 * n - 1);
  for (int i = 0; i < n; ++i) {
    const double norm = x->segment<2>(2 * i).norm();
    if (!(norm > 1e-3 / std::sqrt(static_cast<double>(n)))) {
      r->status = TurntableFitStatus::kStartFailed;
      r->message = std::string("the phase of sweep ") + "xyz"[s.present[i]] +
                   " is undetermined (the field along the turntable axis?)";
      return false;
    }
    x->segment<2>(2 * i) /= norm;
  }
  return true;
}

// f_p W, each column averaged over the sweeps in which it turns.
Eigen::Matrix3d ScaledW(const StartSweeps& s, const Eigen::VectorXd& x) {
  Eigen::Matrix3d wp = Eigen::Matrix3d::Zero();
  for (int j = 0; j < 3; ++j) {
    int count = 0;
    for (int k : s.present) {
      if (k == j) continue;
      wp.col(j) += ColumnMap(*s.by_axis[k], k, j) * x.segment<2>(2 * s.slot[k]);
      ++count;
    }
    wp.col(j) /= count;
  }
  return wp;
}

// The split into axial and perpendicular field (header): c_k = o + t
// (f_p W)_k, t = f_a / f_p = tan e, by linear least squares in (o, t); then
// r's offset, elevation and W = (f_p W) / f_p.
void SplitTheField(const StartSweeps& s, const Eigen::Matrix3d& wp,
                   TurntableStart* r) {
  const int n = static_cast<int>(s.present.size());
  Eigen::MatrixXd g(3 * n, 4);
  Eigen::VectorXd c(3 * n);
  for (int i = 0; i < n; ++i) {
    const int k = s.present[i];
    g.block<3, 3>(3 * i, 0).setIdentity();
    g.block<3, 1>(3 * i, 3) = wp.col(k);
    c.segment<3>(3 * i) = s.by_axis[k]->offset;
  }
  const Eigen::Vector4d ot = g.colPivHouseholderQr().solve(c);
  r->offset = ot.head<3>();
  r->elevation_rad = std::atan(ot(3));
  const double f_p = r->field_magnitude * std::cos(r->elevation_rad);
  r->w = wp / f_p;
}

}  // namespace

TurntableStart ComputeTurntableStart(const std::vector<SweepConstants>& sweeps,
                                     double field_magnitude) {
  TurntableStart r;
  r.status = TurntableFitStatus::kSuccess;
  r.message = "ok";
  r.field_magnitude = field_magnitude > 0.0 ? field_magnitude : 1.0;
  const StartSweeps s = IndexSweeps(sweeps);
  if (s.present.size() < 2) {
    r.status = TurntableFitStatus::kTooFewSweeps;
    r.message =
        "the known-angle start needs sweeps about two or three distinct axes";
    return r;
  }
  Eigen::VectorXd x;
  if (!SolvePhases(s, PhaseSystem(s), &r, &x)) return r;
  Eigen::Matrix3d wp = ScaledW(s, x);
  if (wp.trace() < 0.0) {  // the branch trace(W) > 0 of the header
    x = -x;
    wp = -wp;
  }
  SplitTheField(s, wp, &r);
  for (int i = 0; i < static_cast<int>(s.present.size()); ++i) {
    r.zero_rad(s.present[i]) = std::atan2(x(2 * i + 1), x(2 * i));
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> wsvd(r.w);
  const Eigen::Vector3d ws = wsvd.singularValues();
  if (!(ws(2) > 1e-9 * ws(0))) {
    r.status = TurntableFitStatus::kStartFailed;
    r.message = "the start's sensor matrix is singular";
  }
  return r;
}

}  // namespace magcal
