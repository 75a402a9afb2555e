// The parametric bootstrap of the norm fit's bias correction (magcal/fit.h,
// BiasCorrection::kBootstrap): the bootstrap world, its replicates refitted
// on the fit's threads by the refit the fit hands in, and the corrected
// estimate 2 theta_hat - mean(theta*) with the replicates' spread.
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <exception>
#include <functional>
#include <mutex>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "estimators/common/gauge_free.h"
#include "estimators/norm_fit/cost.h"
#include "estimators/norm_fit/parts.h"
#include "internal/split_mix.h"
#include "magcal/fit.h"

namespace magcal::internal {
namespace {

// The options of a bootstrap refit: the model fitted (no fallback), no
// correction, no covariance, the estimate as the start, one thread each.
FitOptions ReplicateOptions(const FitOptions& options, FitModel model) {
  FitOptions sub = options;
  sub.model = model;
  sub.fallback = false;
  sub.bias_correction = BiasCorrection::kNone;
  sub.determinacy.compute_covariance = false;
  sub.start = FitStart::kGiven;
  sub.num_threads = 1;  // the replicates share the threads instead
  sub.bootstrap_progress = nullptr;
  // A replicate starts at the estimate, one noise draw away from its own
  // optimum: a few iterations. One that needs more counts as failed.
  sub.solver.max_iterations =
      std::min(options.solver.max_iterations, options.bootstrap_max_iterations);
  sub.iteration_budget = sub.solver.max_iterations;
  return sub;
}

// The noise seed: bias_seed mixed with a hash of the data, so that the
// answer is a deterministic function of both while different data sets
// get independent replicates (one fixed noise for every data set would
// make the replicates' own error, 1 / replicates of the variance, the
// same in every calibration: a bias across them).
std::uint64_t NoiseSeed(unsigned long long bias_seed,
                        const std::vector<Eigen::Vector3d>& points) {
  std::uint64_t seed = SplitMix64(bias_seed);
  for (const Eigen::Vector3d& b : points) {
    for (int j = 0; j < 3; ++j) {
      std::uint64_t bits = 0;
      std::memcpy(&bits, &b(j), sizeof bits);
      seed = SplitMix64(seed ^ bits);
    }
  }
  return seed;
}

// The bootstrap world: the fitted ellipsoid's points, the noise added to
// them and the fit each replicate repeats.
struct BootstrapWorld {
  std::vector<Eigen::Vector3d> on_surface;
  const std::vector<Eigen::Vector3d>& sigma;  // per point, or empty
  Eigen::Vector3d level;                       // without per-point sigmas
  Calibration start;
  FitOptions options;
  std::uint64_t seed;
};

// The bootstrap fits: replicate k, on num_threads threads, refits (`refit`)
// noisy points drawn from its own generator, so that the answer does not
// depend on how the replicates are shared among the threads. A failed
// replicate is empty; *iterations gets each one's solver iterations.
std::vector<std::optional<Calibration>> BootstrapFits(
    const BootstrapWorld& world, int replicates, int num_threads, const Refit& refit,
    const std::function<void(int, int)>& progress, std::vector<int>* iterations) {
  std::vector<std::optional<Calibration>> fits(static_cast<std::size_t>(replicates));
  iterations->assign(static_cast<std::size_t>(replicates), 0);
  const std::size_t n = world.on_surface.size();
  std::atomic<int> next{0};
  std::mutex progress_mutex;
  int done = 0;
  auto worker = [&]() {
    std::vector<Eigen::Vector3d> noisy(n);
    for (int k = next++; k < replicates; k = next++) {
      std::mt19937_64 rng(SplitMix64(world.seed + static_cast<std::uint64_t>(k)));
      std::normal_distribution<double> normal(0.0, 1.0);
      for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Vector3d& s = !world.sigma.empty() ? world.sigma[i] : world.level;
        for (int j = 0; j < 3; ++j) noisy[i](j) = world.on_surface[i](j) + s(j) * normal(rng);
      }
      try {
        const FitResult f = refit(noisy, world.sigma, world.start, world.options);
        (*iterations)[static_cast<std::size_t>(k)] = f.summary.iterations;
        if (f.IsSolutionUsable()) fits[static_cast<std::size_t>(k)] = f.calibration;
      } catch (const std::exception&) {
        // counted as a failed replicate (not expected: the points are finite)
      }
      if (progress) {
        const std::lock_guard<std::mutex> lock(progress_mutex);
        progress(++done, replicates);
      }
    }
  };
  const int threads = std::min(num_threads, replicates);
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  return fits;
}

// The standard deviations of the gauge-free vectors of the bootstrap fits
// (offset, sensitivities, non-orthogonality: the first 9 of the vector).
GaugeFreeParameters BootstrapSpread(const std::vector<Eigen::Matrix<double, 9, 1>>& derived) {
  const int used = static_cast<int>(derived.size());
  Eigen::Matrix<double, 9, 1> mean = Eigen::Matrix<double, 9, 1>::Zero(),
                              var = Eigen::Matrix<double, 9, 1>::Zero();
  for (const auto& d : derived) mean += d;
  mean /= used;
  for (const auto& d : derived) var += (d - mean).cwiseAbs2();
  const Eigen::Matrix<double, 9, 1> sd = (var / (used - 1)).cwiseSqrt();
  GaugeFreeParameters spread;
  spread.offset = sd.head<3>();
  spread.sensitivity = sd.segment<3>(3);
  spread.nonorthogonality_rad = sd.tail<3>();
  return spread;
}

}  // namespace

bool BootstrapBiasCorrection(const std::vector<Eigen::Vector3d>& points,
                             const std::vector<Eigen::Vector3d>& sigma,
                             const FitOptions& options, const Refit& refit, FitResult* r) {
  const Calibration c = r->calibration;
  const BootstrapWorld world{OnSurface(points, c, r->field_magnitude), sigma,
                             BootstrapNoise(points, sigma, c, r->field_magnitude, r->model),
                             c, ReplicateOptions(options, r->model),
                             NoiseSeed(options.bias_seed, points)};
  r->bias.noise = world.level;
  r->bias.noise_estimated = sigma.empty();
  const Eigen::Matrix<double, kParameters, 1> theta_hat = ParametersOf(c, options.gauge);
  const int replicates = options.bias_replicates;  // >= 2 (IsValid)
  std::vector<int> iterations;
  const std::vector<std::optional<Calibration>> fits =
      BootstrapFits(world, replicates, options.num_threads, refit,
                    options.bootstrap_progress, &iterations);
  for (int it : iterations) r->bias.iterations += it;

  Eigen::Matrix<double, kParameters, 1> sum = Eigen::Matrix<double, kParameters, 1>::Zero();
  std::vector<Eigen::Matrix<double, 9, 1>> derived;
  int failed = 0;
  for (const std::optional<Calibration>& f : fits) {
    if (!f) {
      ++failed;
      continue;
    }
    sum += ParametersOf(*f, options.gauge);
    // Offset, sensitivities, non-orthogonality: the first 9 of the vector.
    derived.push_back(GaugeFreeVector(f->matrix.inverse(), f->offset).head<9>());
  }
  const int used = replicates - failed;
  if (used < 2 || 4 * failed > replicates) {
    r->summary.warnings.push_back(
        {WarningCode::kBiasCorrectionSkipped,
         "bias correction skipped: " + std::to_string(failed) + " of " +
             std::to_string(replicates) + " bootstrap fits failed"});
    return false;
  }
  const Eigen::Matrix<double, kParameters, 1> theta =
      2.0 * theta_hat - sum / static_cast<double>(used);
  Calibration corrected;
  corrected.matrix = internal::GaugedMatrix(theta.data(), options.gauge);
  corrected.offset = theta.tail<3>();
  if (!IsUsable(corrected)) {
    r->summary.warnings.push_back(
        {WarningCode::kBiasCorrectionSkipped,
         "bias correction skipped: the corrected matrix is singular"});
    return false;
  }
  corrected.matrix = ToGauge(corrected.matrix, options.gauge);
  ApplyBiasCorrection(corrected, r);
  r->bias.bootstrap_std = BootstrapSpread(derived);
  r->bias.corrected = true;
  r->bias.method = BiasCorrection::kBootstrap;
  r->bias.replicates = used;
  if (failed > 0) {
    r->summary.warnings.push_back(
        {WarningCode::kBiasCorrectionPartial,
         "bias correction: " + std::to_string(failed) + " of " +
             std::to_string(replicates) + " bootstrap fits failed"});
  }
  return true;
}
}  // namespace magcal::internal
