// The Allan deviation of a static record (docs/MATH.md section 7).
#include "magcal/allan.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace magcal {
namespace {

// S_k = sum_{i<k} (y_i - mean), k = 0..M: the phase x_k / tau0 of the
// record with its mean removed (which no Allan variance sees, and which
// keeps S small for precision). Accumulated in long double.
void PrefixSum(const double* y, std::int64_t n, std::vector<double>* s) {
  long double mean = 0.0L;
  for (std::int64_t i = 0; i < n; ++i) mean += y[i];
  mean /= static_cast<long double>(n);
  s->resize(static_cast<std::size_t>(n) + 1);
  long double acc = 0.0L;
  (*s)[0] = 0.0;
  for (std::int64_t i = 0; i < n; ++i) {
    acc += static_cast<long double>(y[i]) - mean;
    (*s)[static_cast<std::size_t>(i) + 1] = static_cast<double>(acc);
  }
}

void CheckOverlapping(std::int64_t n, std::int64_t m) {
  if (m < 1 || 2 * m > n - 1) {
    throw std::invalid_argument(
        "overlapping Allan deviation: m = " + std::to_string(m) +
        " needs 1 <= m <= (M - 1) / 2 with M = " + std::to_string(n) +
        " samples");
  }
}

void CheckNonOverlapping(std::int64_t n, std::int64_t m) {
  if (m < 1 || n / m < 2) {
    throw std::invalid_argument(
        "non-overlapping Allan deviation: m = " + std::to_string(m) +
        " needs two clusters of m samples, M = " + std::to_string(n));
  }
}

// sigma^2(m tau0) = sum_{k=0}^{M-2m} (S_{k+2m} - 2 S_{k+m} + S_k)^2
//                   / (2 m^2 (M - 2m + 1))       (allan.h; x = tau0 S)
double OverlappingVariance(const std::vector<double>& s, std::int64_t m) {
  const std::int64_t n = static_cast<std::int64_t>(s.size()) - 1;
  const std::int64_t terms = n - 2 * m + 1;
  const double* p = s.data();
  double sum = 0.0;
  for (std::int64_t k = 0; k < terms; ++k) {
    const double d = p[k + 2 * m] - 2.0 * p[k + m] + p[k];
    sum += d * d;
  }
  const double md = static_cast<double>(m);
  return sum / (2.0 * md * md * static_cast<double>(terms));
}

// eq 12 on the cluster means ybar_k = (S_{(k+1)m} - S_{km}) / m.
double NonOverlappingVariance(const std::vector<double>& s, std::int64_t m) {
  const std::int64_t n = static_cast<std::int64_t>(s.size()) - 1;
  const std::int64_t clusters = n / m;
  const double md = static_cast<double>(m);
  double sum = 0.0;
  double prev = (s[static_cast<std::size_t>(m)] - s[0]) / md;
  for (std::int64_t k = 1; k < clusters; ++k) {
    const double cur = (s[static_cast<std::size_t>((k + 1) * m)] -
                        s[static_cast<std::size_t>(k * m)]) /
                       md;
    sum += (cur - prev) * (cur - prev);
    prev = cur;
  }
  return sum / (2.0 * static_cast<double>(clusters - 1));
}

// sqrt(variance(S, m)) of one channel for each m, once `check` has accepted
// every m.
std::vector<double> Deviations(
    const std::vector<double>& y, const std::vector<std::int64_t>& m,
    void (*check)(std::int64_t, std::int64_t),
    double (*variance)(const std::vector<double>&, std::int64_t)) {
  const auto n = static_cast<std::int64_t>(y.size());
  for (std::int64_t mi : m) check(n, mi);
  std::vector<double> s;
  PrefixSum(y.data(), n, &s);
  std::vector<double> out;
  for (std::int64_t mi : m) out.push_back(std::sqrt(variance(s, mi)));
  return out;
}

// The m of each tau (the nearest m tau0), sorted and without repeats, or the
// octave grid when no tau is given. Throws for a tau outside the record.
std::vector<std::int64_t> AveragingFactors(const AllanOptions& options,
                                           std::int64_t n) {
  if (options.tau_s.empty()) return OctaveGrid(n, options.min_clusters);
  std::vector<std::int64_t> factors;
  for (double t : options.tau_s) {
    const std::int64_t m = AveragingFactor(t, options.rate_hz);
    if (m < 1 || m > MaxAveragingFactor(n)) {
      char tau[32];
      std::snprintf(tau, sizeof tau, "%.6g", t);
      throw std::invalid_argument(
          "ComputeAllan: tau " + std::string(tau) + " s is m = " +
          std::to_string(m) + " samples; the record of " + std::to_string(n) +
          " samples allows 1 <= m <= " +
          std::to_string(MaxAveragingFactor(n)));
    }
    factors.push_back(m);
  }
  std::sort(factors.begin(), factors.end());
  factors.erase(std::unique(factors.begin(), factors.end()), factors.end());
  return factors;
}

}  // namespace

std::vector<double> OverlappingAllanDeviation(
    const std::vector<double>& y, const std::vector<std::int64_t>& m) {
  return Deviations(y, m, CheckOverlapping, OverlappingVariance);
}

std::vector<double> NonOverlappingAllanDeviation(
    const std::vector<double>& y, const std::vector<std::int64_t>& m) {
  return Deviations(y, m, CheckNonOverlapping, NonOverlappingVariance);
}

std::int64_t AveragingFactor(double tau_s, double rate_hz) {
  return static_cast<std::int64_t>(std::llround(tau_s * rate_hz));
}

std::int64_t MaxAveragingFactor(std::int64_t samples) {
  return (samples - 1) / 2;
}

std::vector<std::int64_t> OctaveGrid(std::int64_t samples, int min_clusters) {
  std::vector<std::int64_t> grid;
  if (samples < 3) return grid;
  grid.push_back(1);  // always: tau0 gives the white-noise level
  for (std::int64_t m = 2; 2 * m <= samples - 1 && samples / m >= min_clusters;
       m *= 2) {
    grid.push_back(m);
  }
  return grid;
}

bool AllanOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz)) {
    return fail("rate_hz must be positive and finite");
  }
  if (min_clusters < 2) return fail("min_clusters must be at least 2");
  for (double t : tau_s) {
    if (!(t > 0.0) || !std::isfinite(t)) {
      return fail("every tau must be positive and finite");
    }
  }
  return true;
}

AllanResult ComputeAllan(const Eigen::Ref<const Eigen::MatrixX3d>& samples,
                         const AllanOptions& options) {
  std::string why;
  if (!options.IsValid(&why))
    throw std::invalid_argument("ComputeAllan: " + why);
  const std::int64_t n = samples.rows();
  if (n < 3) {
    throw std::invalid_argument("ComputeAllan: needs at least 3 samples, got " +
                                std::to_string(n));
  }
  AllanResult r;
  r.samples = n;
  r.rate_hz = options.rate_hz;
  const double tau0 = 1.0 / options.rate_hz;
  r.m = AveragingFactors(options, n);
  const auto k = static_cast<Eigen::Index>(r.m.size());
  for (std::int64_t m : r.m) {
    r.tau_s.push_back(static_cast<double>(m) * tau0);
    const double clusters =
        std::floor(static_cast<double>(n) / static_cast<double>(m));
    r.relative_error.push_back(clusters > 1.0
                                   ? 1.0 / std::sqrt(2.0 * (clusters - 1.0))
                                   : std::numeric_limits<double>::infinity());
  }
  r.oadev.resize(3, k);
  r.adev.resize(3, k);
  std::vector<double> s;
  Eigen::VectorXd summed = Eigen::VectorXd::Zero(k);
  for (int j = 0; j < 3; ++j) {
    PrefixSum(samples.col(j).data(), n, &s);
    for (Eigen::Index i = 0; i < k; ++i) {
      const std::int64_t m = r.m[static_cast<std::size_t>(i)];
      const double ovar = OverlappingVariance(s, m);
      summed(i) += ovar;
      r.oadev(j, i) = std::sqrt(ovar);
      r.adev(j, i) = std::sqrt(NonOverlappingVariance(s, m));
    }
    r.white_noise(j) = std::sqrt(OverlappingVariance(s, 1));
    Eigen::Index imin = 0;
    r.oadev.row(j).minCoeff(&imin);
    r.index_at_min(j) = static_cast<int>(imin);
  }
  r.white_noise_density = r.white_noise * std::sqrt(tau0);
  Eigen::Index best = 0;
  summed.minCoeff(&best);
  r.recommended_samples_per_step = r.m[static_cast<std::size_t>(best)];
  r.minimum_found = best + 1 < k;
  return r;
}

}  // namespace magcal
