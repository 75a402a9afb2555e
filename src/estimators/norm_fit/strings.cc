// The text of the norm fit's public types (magcal/fit.h): the names of its
// enums both ways, and FitSummary's brief and full reports.
#include <cstdio>
#include <string>

#include "internal/enum_string.h"
#include "magcal/fit.h"

namespace magcal {

const char* ToString(RobustLoss loss) {
  switch (loss) {
    case RobustLoss::kHuber: return "huber";
    case RobustLoss::kCauchy: return "cauchy";
    case RobustLoss::kNone: break;
  }
  return "none";
}

bool RobustLossFromString(const std::string& text, RobustLoss* loss) {
  return internal::EnumFromString(
      text, {RobustLoss::kNone, RobustLoss::kHuber, RobustLoss::kCauchy}, loss);
}

const char* ToString(CostFormulation formulation) {
  switch (formulation) {
    case CostFormulation::kNormalEquations: return "normal_equations";
    case CostFormulation::kBlocks: return "blocks";
    case CostFormulation::kAutoDiff: return "autodiff";
  }
  return "unknown";
}

const char* ToString(BiasCorrection correction) {
  switch (correction) {
    case BiasCorrection::kNone: return "none";
    case BiasCorrection::kBootstrap: return "bootstrap";
    case BiasCorrection::kAuto: return "auto";
    case BiasCorrection::kAnalytic: return "analytic";
  }
  return "unknown";
}

bool BiasCorrectionFromString(const std::string& text,
                              BiasCorrection* correction) {
  return internal::EnumFromString(
      text,
      {BiasCorrection::kNone, BiasCorrection::kBootstrap, BiasCorrection::kAuto,
       BiasCorrection::kAnalytic},
      correction);
}

const char* ToString(FitStart start) {
  switch (start) {
    case FitStart::kAuto: return "auto";
    case FitStart::kClosedForm: return "sine_fit";
    case FitStart::kEllipsoid: return "ellipsoid";
    case FitStart::kGiven: return "given";
  }
  return "unknown";
}

const char* ToString(FitStatus status) {
  switch (status) {
    case FitStatus::kSuccess: return "success";
    case FitStatus::kNotRun: return "not_run";
    case FitStatus::kTooFewPoints: return "too_few_points";
    case FitStatus::kSingleSweep: return "single_sweep";
    case FitStatus::kCoplanar: return "coplanar";
    case FitStatus::kStartFailed: return "start_failed";
    case FitStatus::kNotPositiveDefinite: return "not_positive_definite";
    case FitStatus::kNoConvergence: return "no_convergence";
    case FitStatus::kUnobservable: return "unobservable";
    case FitStatus::kIterationBudget: return "iteration_budget";
    case FitStatus::kWeak: return "weak";
  }
  return "unknown";
}

const char* ToString(FitModel model) {
  switch (model) {
    case FitModel::kFull: return "full";
    case FitModel::kDiagonal: return "diagonal";
    case FitModel::kSphere: return "sphere";
    case FitModel::kOffsetOnly: return "offset_only";
  }
  return "unknown";
}

bool FitModelFromString(const std::string& text, FitModel* model) {
  return internal::EnumFromString(
      text, {FitModel::kFull, FitModel::kDiagonal, FitModel::kSphere, FitModel::kOffsetOnly},
      model);
}

const char* ToString(FitPoints points) {
  switch (points) {
    case FitPoints::kAuto: return "auto";
    case FitPoints::kSteps: return "steps";
    case FitPoints::kSamples: return "samples";
  }
  return "unknown";
}

bool FitStartFromString(const std::string& text, FitStart* start) {
  return internal::EnumFromString(
      text, {FitStart::kAuto, FitStart::kClosedForm, FitStart::kEllipsoid, FitStart::kGiven},
      start);
}

bool FitPointsFromString(const std::string& text, FitPoints* points) {
  return internal::EnumFromString(
      text, {FitPoints::kAuto, FitPoints::kSteps, FitPoints::kSamples}, points);
}

bool CostFormulationFromString(const std::string& text,
                               CostFormulation* formulation) {
  return internal::EnumFromString(text,
                                  {CostFormulation::kNormalEquations,
                                   CostFormulation::kBlocks, CostFormulation::kAutoDiff},
                                  formulation);
}

bool FitStatusFromString(const std::string& text, FitStatus* status) {
  return internal::EnumFromString(
      text,
      {FitStatus::kNotRun, FitStatus::kSuccess, FitStatus::kTooFewPoints,
       FitStatus::kSingleSweep, FitStatus::kCoplanar, FitStatus::kStartFailed,
       FitStatus::kNotPositiveDefinite, FitStatus::kNoConvergence,
       FitStatus::kUnobservable, FitStatus::kIterationBudget, FitStatus::kWeak},
      status);
}

std::string FitSummary::BriefReport() const {
  char buf[512];
  if (status == FitStatus::kNotRun) return message;
  if (status != FitStatus::kSuccess) {
    std::snprintf(buf, sizeof buf, "Fit failed (%s): %s", ToString(status),
                  message.c_str());
    return buf;
  }
  std::snprintf(buf, sizeof buf,
                "Fit converged: %d iterations, cost %.6g -> %.6g (%s)",
                iterations, initial_cost, final_cost, termination.c_str());
  return buf;
}

std::string FitSummary::FullReport() const {
  std::string out = BriefReport() + "\n";
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "  solves: %d (plain, re-weighting, robust), iterations: %d\n"
                "  cost: initial %.10g, final %.10g\n"
                "  converged: %s\n  solver time: %.6f s\n",
                solves, iterations, initial_cost, final_cost,
                converged ? "yes" : "no", solve_time_s);
  out += buf;
  if (!termination.empty()) out += "  last termination: " + termination + "\n";
  return out;
}

}  // namespace magcal
