// The accuracy study's outputs: the CSV of every cell, the markdown tables,
// the summary table and the gnuplot plots.
#ifndef MAGCAL_BENCH_ACCURACY_WRITERS_H_
#define MAGCAL_BENCH_ACCURACY_WRITERS_H_

#include <string>
#include <vector>

#include "accuracy/runner.h"
#include "accuracy/scenarios.h"

namespace magcal::accuracy {

// `x` printed with `format`, "nan" when not finite.
std::string Num(double x, const char* format = "%.6g");

// Every row, one line each; `field` (uT) gives noise_step_pct_field.
void WriteCsv(const std::string& path, const std::vector<CellResult>& rows,
              double field);

// A table per scenario, with the study's parameters in the header.
void WriteMarkdown(const std::string& path,
                   const std::vector<Scenario>& scenarios,
                   const std::vector<CellResult>& rows,
                   const StudyOptions& options);

// One line per scenario and estimator at the paper's noise levels (0.042 and
// 0.406 uT per sample, or the nearest in the grid) and the largest: the
// table for bench/README.md.
void WriteSummary(const std::string& path,
                  const std::vector<Scenario>& scenarios,
                  const std::vector<CellResult>& rows,
                  const StudyOptions& options);

// The trust scenarios (Scenario::trust): dir/accuracy_trust.csv and
// dir/accuracy_trust.md, per estimator and noise the errors next to the
// bound, the statuses of the trials that were not usable and the counts of
// confidently wrong answers (defined in the markdown).
void WriteTrust(const std::string& dir, const std::vector<Scenario>& scenarios,
                const std::vector<CellResult>& rows,
                const StudyOptions& options);

// The samples-per-step scenarios (Scenario::samples_per_step, not empty):
// dir/accuracy_samples.csv (as accuracy_study.csv) and
// dir/accuracy_samples.md, per estimator and step noise the RMSE and
// efficiency in a column per scenario (offset, sensitivity,
// non-orthogonality).
void WriteSamples(const std::string& dir,
                  const std::vector<Scenario>& scenarios,
                  const std::vector<CellResult>& rows,
                  const StudyOptions& options);

// True when `gnuplot` runs.
bool HaveGnuplot();

// For scenario `s`: dir/accuracy_<name>.dat (the data) and .gp (the script),
// then gnuplot run on it in `dir` to draw accuracy_<name>.png: RMSE against
// noise per sample, log-log, one line per estimator, the bounds dashed;
// panels offset, sensitivity, non-orthogonality and heading (as calibrated,
// and dashed with the gauge rotation removed for the norm-only estimators).
void WritePlot(const std::string& dir, const Scenario& s,
               const std::vector<CellResult>& rows);

}  // namespace magcal::accuracy

#endif  // MAGCAL_BENCH_ACCURACY_WRITERS_H_
