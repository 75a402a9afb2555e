// Allan deviation of a static record (docs/MATH.md section 7): the overlapping
// estimator of IEEE Std 952 / NIST SP 1065 and the non-overlapping one of
// the paper's eq 12, per channel, and the samples per step where averaging
// stops paying.
//
// With y_1..y_M the samples of one channel (rate 1 / tau0) and the phase
// x_k = tau0 sum_{i<=k} y_i (x_0 = 0, M + 1 phase points), at tau = m tau0:
//   overlapping:     sigma^2(tau) = sum_{k=0}^{M-2m} (x_{k+2m} - 2 x_{k+m}
//                                    + x_k)^2 / (2 tau^2 (M - 2m + 1))
//   non-overlapping: sigma^2(tau) = sum_{k=1}^{n-1} (ybar_{k+1} - ybar_k)^2
//                                    / (2 (n - 1))                 (eq 12)
// with ybar_k the means of n = floor(M / m) consecutive clusters of m
// samples. Both from one prefix sum of y (mean removed first, for
// precision): O(M) per tau for the overlapping, O(M / m) for the other.
// The deviation is in the input units; tau0 cancels, so it only sets the
// tau axis.
#ifndef MAGCAL_ALLAN_H_
#define MAGCAL_ALLAN_H_

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace magcal {

// One channel, for the averaging factors m (each 1 <= m <= (M - 1) / 2 for
// the overlapping, m <= M / 2 for the non-overlapping estimator). Throw
// std::invalid_argument for an m out of range.
std::vector<double> OverlappingAllanDeviation(
    const std::vector<double>& y, const std::vector<std::int64_t>& m);
std::vector<double> NonOverlappingAllanDeviation(
    const std::vector<double>& y, const std::vector<std::int64_t>& m);

// The octave grid m = 1, 2, 4, ... with at least `min_clusters`
// non-overlapping clusters (floor(M / m) >= min_clusters) and m <= (M - 1) / 2.
std::vector<std::int64_t> OctaveGrid(std::int64_t samples, int min_clusters);

// The averaging factor of a tau: the nearest m, m tau0 = m / rate_hz, as
// ComputeAllan rounds AllanOptions::tau_s.
std::int64_t AveragingFactor(double tau_s, double rate_hz);
// The largest averaging factor the overlapping estimator allows on M
// samples, (M - 1) / 2.
std::int64_t MaxAveragingFactor(std::int64_t samples);

struct AllanOptions {
  // Sample rate, Hz (tau0 = 1 / rate_hz). Required, > 0.
  double rate_hz = 0.0;
  // Taus to evaluate, s; each is rounded to the nearest m tau0 (reported in
  // AllanResult::tau_s). Empty (default): the octave grid.
  std::vector<double> tau_s;
  // The octave grid stops where fewer than this many non-overlapping
  // clusters remain: with n clusters eq 12 has n - 1 differences, and the
  // relative uncertainty of the deviation is about 1 / sqrt(2 (n - 1)), so
  // the default 8 keeps it below about 27 %.
  int min_clusters = 8;

  bool IsValid(std::string* error) const;
};

struct AllanResult {
  std::vector<double> tau_s;    // m tau0, [K]
  std::vector<std::int64_t> m;  // [K]
  Eigen::MatrixXd oadev;        // [3][K], overlapping
  Eigen::MatrixXd adev;         // [3][K], non-overlapping (eq 12)
  // The relative 1-sigma uncertainty of oadev at each tau, the same for the
  // three channels: 1 / sqrt(2 (n - 1)) with n = floor(M / m) clusters
  // (IEEE Std 952 annex C; the grid keeps n >= AllanOptions::min_clusters).
  std::vector<double> relative_error;  // [K]
  // White-noise level per channel: the overlapping deviation at tau0
  // (m = 1), which for white noise is the 1-sigma noise of one sample
  // (sigma^2(tau0) = E[(y_{k+1} - y_k)^2] / 2 = sigma^2). Taken at tau0 and
  // not fitted in the -1/2 slope region, so quantization and any other
  // noise that is white at tau0 are included. Computed whether or not
  // m = 1 is among the taus.
  Eigen::Vector3d white_noise =
      Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  // The same as a density, white_noise sqrt(tau0): input units sqrt(s).
  Eigen::Vector3d white_noise_density =
      Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  // Per channel: index into tau_s of the minimum overlapping deviation.
  Eigen::Vector3i index_at_min = Eigen::Vector3i::Constant(-1);
  // Samples per step where averaging stops paying: m at the minimum of the
  // summed overlapping variance sum_j sigma_j^2(tau) (the noise of the
  // field vector of a step mean), as the paper picks its dwell.
  std::int64_t recommended_samples_per_step = 0;
  // False when that minimum is the largest tau evaluated: averaging still
  // paid up to the end of the grid (the record is too short to see where
  // it stops), so the recommendation is only a lower bound.
  bool minimum_found = false;
  std::int64_t samples = 0;  // M
  double rate_hz = 0.0;
};

// `samples` holds one row per sample, columns x, y, z, in time order. Throws
// std::invalid_argument for invalid options, fewer than 3 samples, or a tau
// out of range.
AllanResult ComputeAllan(const Eigen::Ref<const Eigen::MatrixX3d>& samples,
                         const AllanOptions& options);

}  // namespace magcal

#endif  // MAGCAL_ALLAN_H_
