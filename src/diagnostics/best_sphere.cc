// The geometric best circle or sphere: algebraic (Kasa) start, then
// Levenberg-Marquardt on the radial distances (docs/MATH.md section 6).
#include "diagnostics/best_sphere.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/QR>

namespace magcal::internal {
namespace {

template <int Dim>
using Vec = Eigen::Matrix<double, Dim, 1>;

template <int Dim>
double Cost(const std::vector<Vec<Dim>>& points, const Vec<Dim>& c, double r) {
  double cost = 0.0;
  for (const auto& p : points) {
    const double d = (p - c).norm() - r;
    cost += d * d;
  }
  return cost;
}

template <int Dim>
double MeanDistance(const std::vector<Vec<Dim>>& points, const Vec<Dim>& c) {
  double sum = 0.0;
  for (const auto& p : points) sum += (p - c).norm();
  return sum / static_cast<double>(points.size());
}

// The algebraic (Kasa) centre about the centroid, for conditioning:
// |q|^2 = 2 c.q + k with q = p - centroid, k = R^2 - |c|^2. False when the
// points are collinear (circle) or coplanar (sphere).
template <int Dim>
bool KasaCentre(const std::vector<Vec<Dim>>& points, Vec<Dim>* centre) {
  const auto n = static_cast<Eigen::Index>(points.size());
  Vec<Dim> centroid = Vec<Dim>::Zero();
  for (const Vec<Dim>& p : points) centroid += p;
  centroid /= static_cast<double>(n);
  Eigen::MatrixXd a(n, Dim + 1);
  Eigen::VectorXd rhs(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Vec<Dim> q = points[static_cast<std::size_t>(i)] - centroid;
    a.row(i).head(Dim) = 2.0 * q.transpose();
    a(i, Dim) = 1.0;
    rhs(i) = q.squaredNorm();
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  qr.setThreshold(1e-10);
  if (qr.rank() < Dim + 1) return false;
  const Eigen::VectorXd s = qr.solve(rhs);
  *centre = centroid + s.head(Dim);
  return true;
}

// The Gauss-Newton normal equations J^T J, J^T r of r_i = |p_i - c| - R
// with dr_i/dc = -(p_i - c)^T / |p_i - c|, dr_i/dR = -1 (the last unknown,
// present when the radius is fitted).
template <int Dim>
void NormalEquations(const std::vector<Vec<Dim>>& points, const Vec<Dim>& c,
                     double r, bool fit_radius, Eigen::MatrixXd* jtj,
                     Eigen::VectorXd* jtr) {
  const int np = Dim + (fit_radius ? 1 : 0);
  *jtj = Eigen::MatrixXd::Zero(np, np);
  *jtr = Eigen::VectorXd::Zero(np);
  Eigen::VectorXd row(np);
  for (const Vec<Dim>& p : points) {
    const Vec<Dim> diff = p - c;
    const double dist = diff.norm();
    const double res = dist - r;
    if (dist > 0.0) {
      row.head(Dim) = -diff / dist;
    } else {
      row.head(Dim).setZero();
    }
    if (fit_radius) row(Dim) = -1.0;
    jtj->noalias() += row * row.transpose();
    jtr->noalias() += row * res;
  }
}

// The state of the Levenberg-Marquardt iteration.
template <int Dim>
struct LmState {
  Vec<Dim> c;
  double r = 0.0;
  double cost = 0.0;
  double lambda = 1e-4;
};

// One Levenberg-Marquardt iteration: raises the damping until a step lowers
// the cost (up to 30 tries) and takes it. True when the iteration is over:
// no step descends any more, or the step or the cost change is below the
// tolerance (at the minimum to rounding).
template <int Dim>
bool LmIteration(const std::vector<Vec<Dim>>& points, bool fit_radius,
                 double tolerance, double scale, LmState<Dim>* s) {
  Eigen::MatrixXd jtj;
  Eigen::VectorXd jtr;
  NormalEquations<Dim>(points, s->c, s->r, fit_radius, &jtj, &jtr);
  for (int tries = 0; tries < 30; ++tries) {
    Eigen::MatrixXd lhs = jtj;
    lhs.diagonal() += s->lambda * jtj.diagonal().cwiseMax(1e-300);
    const Eigen::VectorXd delta = lhs.ldlt().solve(-jtr);
    const Vec<Dim> c_new = s->c + delta.head(Dim);
    const double r_new = fit_radius ? s->r + delta(Dim) : s->r;
    const double cost_new = Cost<Dim>(points, c_new, r_new);
    if (cost_new <= s->cost) {
      const bool small_step = delta.norm() <= tolerance * scale;
      const bool small_change = s->cost - cost_new <= tolerance * s->cost;
      s->c = c_new;
      s->r = r_new;
      s->cost = cost_new;
      s->lambda = std::max(s->lambda / 10.0, 1e-12);
      return small_step || small_change;
    }
    s->lambda *= 10.0;
  }
  return true;  // no step descends
}

}  // namespace

template <int Dim>
BestSphere<Dim> FitBestSphere(const std::vector<Vec<Dim>>& points,
                              const BestSphereOptions& options) {
  BestSphere<Dim> out;
  const bool fit_radius = !(options.fixed_radius > 0.0);
  const int unknowns = (options.fit_centre ? Dim : 0) + (fit_radius ? 1 : 0);
  const auto n = static_cast<Eigen::Index>(points.size());
  if (n < std::max(unknowns, 1)) return out;  // kDegenerate
  if (!options.fit_centre) {
    out.centre.setZero();
    out.radius =
        fit_radius ? MeanDistance<Dim>(points, out.centre) : options.fixed_radius;
    out.status = ShapeFitStatus::kSuccess;
    return out;
  }
  LmState<Dim> s;
  if (!KasaCentre<Dim>(points, &s.c)) return out;  // kDegenerate
  // The algebraic radius would be sqrt(k + |c - centroid|^2); the mean
  // distance is the least-squares radius for this centre and a better start.
  s.r = fit_radius ? MeanDistance<Dim>(points, s.c) : options.fixed_radius;
  const double scale = std::max(s.r, std::numeric_limits<double>::min());
  s.cost = Cost<Dim>(points, s.c, s.r);
  out.status = ShapeFitStatus::kMaxIterations;
  int it = 0;
  for (; it < options.max_iterations; ++it) {
    if (s.cost <= 1e-30 * scale * scale * static_cast<double>(n)) {
      out.status = ShapeFitStatus::kSuccess;  // points on the sphere
      break;
    }
    if (LmIteration<Dim>(points, fit_radius, options.tolerance, scale, &s)) {
      out.status = ShapeFitStatus::kSuccess;
      ++it;
      break;
    }
  }
  out.centre = s.c;
  out.radius = s.r;
  out.iterations = it;
  return out;
}

template BestSphere<2> FitBestSphere<2>(const std::vector<Eigen::Vector2d>&,
                                        const BestSphereOptions&);
template BestSphere<3> FitBestSphere<3>(const std::vector<Eigen::Vector3d>&,
                                        const BestSphereOptions&);

}  // namespace magcal::internal
