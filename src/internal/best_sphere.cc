#include "internal/best_sphere.h"

#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/QR>

namespace magcal::internal {

const char* ToString(BestSphereStatus status) {
  switch (status) {
    case BestSphereStatus::kConverged:
      return "converged";
    case BestSphereStatus::kMaxIterations:
      return "max_iterations";
    case BestSphereStatus::kDegenerate:
      return "degenerate";
  }
  return "unknown";
}

namespace {

template <int Dim>
double Cost(const std::vector<Eigen::Matrix<double, Dim, 1>>& points,
            const Eigen::Matrix<double, Dim, 1>& c, double r) {
  double cost = 0.0;
  for (const auto& p : points) {
    const double d = (p - c).norm() - r;
    cost += d * d;
  }
  return cost;
}

template <int Dim>
double MeanDistance(const std::vector<Eigen::Matrix<double, Dim, 1>>& points,
                    const Eigen::Matrix<double, Dim, 1>& c) {
  double sum = 0.0;
  for (const auto& p : points) sum += (p - c).norm();
  return sum / static_cast<double>(points.size());
}

}  // namespace

template <int Dim>
BestSphere<Dim> FitBestSphere(
    const std::vector<Eigen::Matrix<double, Dim, 1>>& points,
    const BestSphereOptions& options) {
  using Vec = Eigen::Matrix<double, Dim, 1>;
  BestSphere<Dim> out;
  const bool fit_radius = !(options.fixed_radius > 0.0);
  const int unknowns = (options.fit_centre ? Dim : 0) + (fit_radius ? 1 : 0);
  const auto n = static_cast<Eigen::Index>(points.size());
  if (n < std::max(unknowns, 1)) return out;  // kDegenerate

  if (!options.fit_centre) {
    out.centre.setZero();
    out.radius =
        fit_radius ? MeanDistance(points, out.centre) : options.fixed_radius;
    out.status = BestSphereStatus::kConverged;
    return out;
  }

  // Algebraic (Kasa) start about the centroid, for conditioning:
  // |q|^2 = 2 c.q + k with q = p - centroid, k = R^2 - |c|^2.
  Vec centroid = Vec::Zero();
  for (const Vec& p : points) centroid += p;
  centroid /= static_cast<double>(n);
  Eigen::MatrixXd a(n, Dim + 1);
  Eigen::VectorXd rhs(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Vec q = points[static_cast<std::size_t>(i)] - centroid;
    a.row(i).head(Dim) = 2.0 * q.transpose();
    a(i, Dim) = 1.0;
    rhs(i) = q.squaredNorm();
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  qr.setThreshold(1e-10);
  if (qr.rank() < Dim + 1) return out;  // collinear / coplanar: kDegenerate
  const Eigen::VectorXd s = qr.solve(rhs);
  Vec c = centroid + s.head(Dim);
  // The algebraic radius would be sqrt(k + |c - centroid|^2); the mean
  // distance is the least-squares radius for this centre and a better start.
  double r = fit_radius ? MeanDistance(points, c) : options.fixed_radius;
  const double scale = std::max(r, std::numeric_limits<double>::min());

  // Levenberg-Marquardt on (c, R) or c alone.
  const int np = Dim + (fit_radius ? 1 : 0);
  double cost = Cost(points, c, r);
  double lambda = 1e-4;
  out.status = BestSphereStatus::kMaxIterations;
  int it = 0;
  for (; it < options.max_iterations; ++it) {
    if (cost <= 1e-30 * scale * scale * static_cast<double>(n)) {
      out.status = BestSphereStatus::kConverged;  // points on the sphere
      break;
    }
    Eigen::MatrixXd jtj = Eigen::MatrixXd::Zero(np, np);
    Eigen::VectorXd jtr = Eigen::VectorXd::Zero(np);
    Eigen::VectorXd row(np);
    for (const Vec& p : points) {
      const Vec diff = p - c;
      const double dist = diff.norm();
      const double res = dist - r;
      if (dist > 0.0) {
        row.head(Dim) = -diff / dist;
      } else {
        row.head(Dim).setZero();
      }
      if (fit_radius) row(Dim) = -1.0;
      jtj.noalias() += row * row.transpose();
      jtr.noalias() += row * res;
    }
    bool accepted = false;
    bool small_step = false;
    for (int tries = 0; tries < 30 && !accepted; ++tries) {
      Eigen::MatrixXd lhs = jtj;
      lhs.diagonal() += lambda * jtj.diagonal().cwiseMax(1e-300);
      const Eigen::VectorXd delta = lhs.ldlt().solve(-jtr);
      const Vec c_new = c + delta.head(Dim);
      const double r_new = fit_radius ? r + delta(Dim) : r;
      const double cost_new = Cost(points, c_new, r_new);
      if (cost_new <= cost) {
        small_step = delta.norm() <= options.tolerance * scale;
        const bool small_change = cost - cost_new <= options.tolerance * cost;
        c = c_new;
        r = r_new;
        cost = cost_new;
        accepted = true;
        lambda = std::max(lambda / 10.0, 1e-12);
        if (small_change) small_step = true;
      } else {
        lambda *= 10.0;
      }
    }
    if (!accepted || small_step) {
      // No descent is possible any more: at the minimum to rounding.
      out.status = BestSphereStatus::kConverged;
      ++it;
      break;
    }
  }
  out.centre = c;
  out.radius = r;
  out.iterations = it;
  return out;
}

template BestSphere<2> FitBestSphere<2>(const std::vector<Eigen::Vector2d>&,
                                        const BestSphereOptions&);
template BestSphere<3> FitBestSphere<3>(const std::vector<Eigen::Vector3d>&,
                                        const BestSphereOptions&);

}  // namespace magcal::internal
