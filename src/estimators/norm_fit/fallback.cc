// The model fallback of the norm fit (FitOptions::fallback): the fit of one
// model, from the start's coverage test to the bias step, why the data do
// not determine a model that failed, and the smaller models tried in turn on
// what is left of the iteration budget (estimators/norm_fit/parts.h).
#include <cctype>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "estimators/norm_fit/model.h"
#include "estimators/norm_fit/parts.h"
#include "magcal/fit.h"

namespace magcal::internal {
namespace {

// How far the offset may run from the start's, in start radii, before a
// smaller model's fit with a yet smaller one to fall back on is stopped
// (RunOffMessage; see WhyStopped).
constexpr double kRunOffRadii = 1.0;

// One model's fit, and why the data do not determine it: what lets a
// smaller model try (empty when they do, or when the fit failed otherwise).
struct ModelFit {
  FitResult r;
  std::string undetermined;
  SolveLog log;         // the solves so far, this model's included
  bool solved = false;  // r is the solution (before the bias step), not a failure
};

// The distance of r's offset from its start's, in units of the start's
// radius in raw units (F over the RMS row norm of the start's M).
double OffsetRunInRadii(const FitResult& r) {
  const double radius = r.field_magnitude * std::sqrt(3.0) / r.start.matrix.norm();
  return (r.calibration.offset - r.start.offset).norm() / radius;
}

// Why the data do not determine a fit that TakeSolution rejected: it ran off
// to a singular M; or its offset ran off (RunOff during the solve, or at
// least one start radius by the time the solver stopped unconverged, where
// a fit from a start that describes the data converges within a fraction of
// it); or the solver stopped unconverged where the tests of determinacy
// fail. Empty otherwise.
std::string WhyStopped(const FitResult& failed, const FitOptions& options, Solves* solves) {
  if (failed.summary.status == FitStatus::kNotPositiveDefinite) {
    return "the solve ran off to a singular matrix";
  }
  if (solves->RanOff()) return failed.summary.message;
  const std::string stopped =
      "the solver stopped without converging (" + failed.summary.solver_outcome + ")";
  const double run = OffsetRunInRadii(failed);
  if (run > kRunOffRadii) {
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  " with the offset %.3g times the start's radius from the start's: the "
                  "model's least squares have no minimum near the data (a flatter "
                  "surface than its ellipsoids fits them better, as points on one side "
                  "of the sphere allow)",
                  run);
    return stopped + buf;
  }
  const Determinacy d = TestDeterminacy(options, solves, failed);
  if (d.why.empty()) return "";
  return stopped + ", and where it stopped " + d.why;
}

// The fit of one model from `start` (projected on it), its solves counted
// on from `log`, up to the bias step: set-up, the solves, the solution and
// the determinacy tests. With `watch` (a smaller model to fall back on) a
// solve whose offset runs off is stopped.
ModelFit SolveModel(const std::vector<Eigen::Vector3d>& points,
                    const std::vector<Eigen::Vector3d>& sigma, const Calibration& start,
                    const FitOptions& options, FitModel model, const SolveLog& log,
                    bool watch) {
  ModelFit out;
  out.log = log;
  FitResult& r = out.r;
  r = NewResult(options, points.size());
  r.model = model;
  // Called directly, the start is the caller's.
  r.start_used = options.start == FitStart::kAuto ? FitStart::kGiven : options.start;
  r.points.loss = options.loss;
  r.calibration = start;
  if (StepOutcome o = CheckCoverageAndStart(points, start, options, &r); o.refused) {
    r = std::move(o.failure);
    return out;
  }
  Solves solves;
  solves.log = log;
  solves.p = StartProblem(points, sigma, r.start, model, &r.points.weighted);
  if (watch) {
    // The start's radius in raw units: F over the RMS row norm of M.
    const double radius = r.field_magnitude * std::sqrt(3.0) / r.start.matrix.norm();
    solves.run_off =
        std::make_unique<RunOff>(solves.p.o, r.start.offset, kRunOffRadii * radius);
  }
  StepOutcome o = SolveAll(points, sigma, options, &solves, &r);
  if (o.refused) {
    out.undetermined = o.failure.summary.message;
  } else if ((o = TakeSolution(points, options, &solves, &r)).refused) {
    out.undetermined = WhyStopped(o.failure, options, &solves);
  } else if ((o = DetermineSolution(options, &solves, &r)).refused) {
    out.undetermined = o.failure.summary.message;
  }
  out.log = solves.log;
  if (o.refused) {
    r = std::move(o.failure);
    return out;
  }
  out.solved = true;
  return out;
}

// A fit that has passed its last step.
void Succeed(FitResult* r) {
  r->summary.status = FitStatus::kSuccess;
  r->summary.message = "ok";
}

// A bootstrap refit (ReplicateOptions: the model fitted, no fallback, no
// correction, no covariance, from the estimate): the fit of that model up to
// the bias step (SolveModel) and nothing a replicate does not use. The
// design test (AssessNormDesign, twice in a full fit: CorrectBias and
// JudgeDesign) was about a third of a replicate's time; the estimate the
// replicates start from is judged by it. The bias step takes it as its
// Refit.
FitResult FitReplicate(const std::vector<Eigen::Vector3d>& points,
                       const std::vector<Eigen::Vector3d>& sigma, const Calibration& start,
                       const FitOptions& options) {
  ModelFit f = SolveModel(points, sigma, start, options, options.model, SolveLog(), false);
  if (f.solved) Succeed(&f.r);
  return f.r;
}

// The fit of one model (SolveModel), then the bias step, which refits its
// bootstrap replicates with FitReplicate.
ModelFit FitModelToPoints(const std::vector<Eigen::Vector3d>& points,
                          const std::vector<Eigen::Vector3d>& sigma, const Calibration& start,
                          const FitOptions& options, FitModel model, const SolveLog& log,
                          bool watch) {
  ModelFit out = SolveModel(points, sigma, start, options, model, log, watch);
  if (!out.solved) return out;
  CorrectBias(points, sigma, options, FitReplicate, &out.r);
  Succeed(&out.r);
  return out;
}

// The models to try: options.model, then with the fallback the smaller
// ones down to the sphere. Offset only is never chosen for the caller: it
// takes the readings to be in the field's units, and where a sensor's scale
// is off by a few percent its offset is off by as many percent of F, an
// error no test on the data sees (docs/MATH.md section 3.2).
std::vector<FitModel> ModelsToTry(const FitOptions& options) {
  std::vector<FitModel> models = {options.model};
  if (!options.fallback) return models;
  for (FitModel m : {FitModel::kDiagonal, FitModel::kSphere}) {
    if (static_cast<int>(m) <= static_cast<int>(options.model)) continue;
    models.push_back(m);
  }
  return models;
}

// "Full model: the data do not determine ...": why a model was not fitted.
std::string ModelReason(const ModelFit& f) {
  std::string name = ModelName(f.r.model);
  name[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(name[0])));
  const std::string why = !f.undetermined.empty()
                              ? f.undetermined
                              : std::string(ToString(f.r.summary.status)) + ": " +
                                    f.r.summary.message;
  return name + " model: " + why;
}

}  // namespace

std::string ModelName(FitModel model) {
  return model == FitModel::kOffsetOnly ? "offset-only" : ToString(model);
}

FitResult FitWithFallback(const std::vector<Eigen::Vector3d>& points,
                          const std::vector<Eigen::Vector3d>& sigma, const Calibration& start,
                          const FitOptions& options) {
  const std::vector<FitModel> models = ModelsToTry(options);
  // The first model is fitted as without the fallback (its failure, when no
  // smaller model is determined, is the one fallback = false gives).
  ModelFit first =
      FitModelToPoints(points, sigma, start, options, models.front(), SolveLog(), false);
  if (first.r.IsSolutionUsable() || first.undetermined.empty() || models.size() == 1) {
    return first.r;
  }
  // The fallback: the smaller models in turn, on what is left of the budget;
  // a solve whose offset runs off is stopped where a smaller model follows.
  std::string reason = ModelReason(first);
  SolveLog log = first.log;
  for (std::size_t k = 1; k < models.size() && log.iterations < options.iteration_budget;
       ++k) {
    ModelFit next = FitModelToPoints(points, sigma, start, options, models[k], log.NextModel(),
                                     k + 1 < models.size());
    log = next.log;
    if (next.r.IsSolutionUsable()) {
      next.r.model_reason = reason;
      next.r.summary.warnings.insert(
          next.r.summary.warnings.begin(),
          Warning{WarningCode::kModelFallback,
                  "the data do not determine the " + ModelName(models.front()) +
                      " model: fitted the " +
                      internal::ModelDescription(models[k]) + " instead. " +
                      reason});
      return next.r;
    }
    reason += ". " + ModelReason(next);
  }
  first.r.model_reason = "No smaller model is determined either. " + reason;
  if (options.field_magnitude > 0.0) {
    first.r.model_reason +=
        ". With readings already in the field's units (a sensor whose scale is trusted), "
        "the offset alone may be determined: FitModel::kOffsetOnly (--model offset_only)";
  }
  first.r.summary.iterations = log.iterations;
  first.r.summary.solves = log.solves;
  first.r.summary.solve_time_s = log.time_s;
  return first.r;
}

}  // namespace magcal::internal
