// The text of the norm fit's public types (magcal/fit.h): the names of its
// enums both ways, and FitSummary's brief and full reports.
#include <cstdio>
#include <string>

#include "internal/enum_table.h"
#include "magcal/fit.h"

namespace magcal {

namespace {

constexpr internal::EnumName<CostFormulation> kCostFormulationNames[] = {
    {CostFormulation::kNormalEquations, "normal_equations"},
    {CostFormulation::kBlocks, "blocks"},
    {CostFormulation::kAutoDiff, "autodiff"},
};

constexpr internal::EnumName<BiasCorrection> kBiasCorrectionNames[] = {
    {BiasCorrection::kNone, "none"},
    {BiasCorrection::kBootstrap, "bootstrap"},
    {BiasCorrection::kAuto, "auto"},
    {BiasCorrection::kAnalytic, "analytic"},
};

constexpr internal::EnumName<FitStart> kFitStartNames[] = {
    {FitStart::kAuto, "auto"},
    {FitStart::kClosedForm, "sine_fit"},
    {FitStart::kEllipsoid, "ellipsoid"},
    {FitStart::kGiven, "given"},
};

constexpr internal::EnumName<FitStatus> kFitStatusNames[] = {
    {FitStatus::kSuccess, "success"},
    {FitStatus::kNotRun, "not_run"},
    {FitStatus::kTooFewPoints, "too_few_points"},
    {FitStatus::kSingleSweep, "single_sweep"},
    {FitStatus::kCoplanar, "coplanar"},
    {FitStatus::kStartFailed, "start_failed"},
    {FitStatus::kNotPositiveDefinite, "not_positive_definite"},
    {FitStatus::kNoConvergence, "no_convergence"},
    {FitStatus::kUnobservable, "unobservable"},
    {FitStatus::kIterationBudget, "iteration_budget"},
    {FitStatus::kWeak, "weak"},
};

constexpr internal::EnumName<FitModel> kFitModelNames[] = {
    {FitModel::kFull, "full"},
    {FitModel::kDiagonal, "diagonal"},
    {FitModel::kSphere, "sphere"},
    {FitModel::kOffsetOnly, "offset_only"},
};

constexpr internal::EnumName<FitPoints> kFitPointsNames[] = {
    {FitPoints::kAuto, "auto"},
    {FitPoints::kSteps, "steps"},
    {FitPoints::kSamples, "samples"},
};

}  // namespace

const char* ToString(CostFormulation formulation) {
  return internal::NameOf(formulation, kCostFormulationNames);
}

const char* ToString(BiasCorrection correction) {
  return internal::NameOf(correction, kBiasCorrectionNames);
}

bool BiasCorrectionFromString(const std::string& text,
                              BiasCorrection* correction) {
  return internal::ValueOf(text, kBiasCorrectionNames, correction);
}

const char* ToString(FitStart start) {
  return internal::NameOf(start, kFitStartNames);
}

const char* ToString(FitStatus status) {
  return internal::NameOf(status, kFitStatusNames);
}

const char* ToString(FitModel model) {
  return internal::NameOf(model, kFitModelNames);
}

bool FitModelFromString(const std::string& text, FitModel* model) {
  return internal::ValueOf(text, kFitModelNames, model);
}

const char* ToString(FitPoints points) {
  return internal::NameOf(points, kFitPointsNames);
}

bool FitStartFromString(const std::string& text, FitStart* start) {
  return internal::ValueOf(text, kFitStartNames, start);
}

bool FitPointsFromString(const std::string& text, FitPoints* points) {
  return internal::ValueOf(text, kFitPointsNames, points);
}

bool CostFormulationFromString(const std::string& text,
                               CostFormulation* formulation) {
  return internal::ValueOf(text, kCostFormulationNames, formulation);
}

bool FitStatusFromString(const std::string& text, FitStatus* status) {
  return internal::ValueOf(text, kFitStatusNames, status);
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
