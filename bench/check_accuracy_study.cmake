# Runs `magcal_accuracy_study --quick` and checks that its outputs are written
# and well-formed. Arguments: -DPROGRAM=<path> -DOUT_DIR=<dir>.
cmake_minimum_required(VERSION 3.16)
file(REMOVE_RECURSE ${OUT_DIR})
execute_process(COMMAND ${PROGRAM} --quick --threads 2 --out ${OUT_DIR}
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "magcal_accuracy_study --quick failed (${rc}):\n${err}")
endif()

# The CSV: the header, then rows with as many fields, numbers where expected.
file(STRINGS ${OUT_DIR}/accuracy_study.csv lines)
list(LENGTH lines n)
if(n LESS 10)
  message(FATAL_ERROR "accuracy_study.csv has ${n} lines")
endif()
list(GET lines 0 header)
if(NOT header MATCHES "^scenario,estimator,reference_bound,noise_sample_ut,")
  message(FATAL_ERROR "accuracy_study.csv: unexpected header: ${header}")
endif()
string(REPLACE "," ";" header_fields "${header}")
list(LENGTH header_fields columns)
math(EXPR last "${n} - 1")
set(estimators "")
set(checked_efficiencies 0)
foreach(i RANGE 1 ${last})
  list(GET lines ${i} row)
  string(REPLACE "," ";" fields "${row}")
  list(LENGTH fields count)
  if(NOT count EQUAL columns)
    message(FATAL_ERROR "accuracy_study.csv line ${i}: ${count} fields, expected ${columns}: ${row}")
  endif()
  list(GET fields 1 estimator)
  list(GET fields 3 noise)
  list(GET fields 6 usable_trials)
  list(GET fields 8 offset_rmse)
  # An estimator whose status refused every trial (e.g. the closed form when
  # its assumptions fail) has no error to report: nan, with 0 usable trials.
  if(offset_rmse STREQUAL "nan" AND usable_trials STREQUAL "0")
    set(offset_rmse 0)
  endif()
  if(NOT noise MATCHES "^[0-9.e+-]+$" OR NOT offset_rmse MATCHES "^[0-9.e+-]+$")
    message(FATAL_ERROR "accuracy_study.csv line ${i}: not numbers: ${row}")
  endif()
  list(APPEND estimators ${estimator})
  # The fits that sit at the bound (the norm fits and the known-angle fit on
  # the paper's design and on free rotation) must keep their offset
  # efficiency, RMS error / bound, in the interval their trials allow. The
  # efficiency squared is the mean of 3K squared standardised errors (K
  # trials, 3 offset components): mean 1, standard deviation sqrt(2 / 3K),
  # 0.183 for the quick run's K = 20; four of them either side, 1 +- 0.73,
  # puts the efficiency in [sqrt(0.27), sqrt(1.73)] = [0.52, 1.32]. (The quick
  # run is deterministic: fixed seeds, so a row leaves the interval only when
  # the estimator changed.)
  list(GET fields 0 scenario)
  list(GET fields 11 efficiency)
  if((scenario STREQUAL "seed" OR scenario STREQUAL "free") AND
     estimator MATCHES "^(fit_triangular|fit_symmetric|turntable)$" AND
     usable_trials EQUAL 20)
    if(efficiency LESS 0.52 OR efficiency GREATER 1.32)
      message(FATAL_ERROR "accuracy_study.csv line ${i}: ${estimator} on ${scenario} at "
                          "${noise} uT has offset efficiency ${efficiency}, outside the "
                          "[0.52, 1.32] that 20 trials allow: ${row}")
    endif()
    math(EXPR checked_efficiencies "${checked_efficiencies} + 1")
  endif()
endforeach()
if(checked_efficiencies LESS 6)
  message(FATAL_ERROR "accuracy_study.csv: only ${checked_efficiencies} efficiency rows checked")
endif()
foreach(required literal sine_fit ellipsoid fit_triangular fit_symmetric turntable
                 bound_norm_only bound_known_angle)
  if(NOT required IN_LIST estimators)
    message(FATAL_ERROR "accuracy_study.csv has no rows for ${required}")
  endif()
endforeach()

# The markdown: a title and a table per scenario.
file(READ ${OUT_DIR}/accuracy_study.md md)
foreach(section "# Accuracy study" "## seed" "## free" "| estimator | noise/sample uT |")
  string(FIND "${md}" "${section}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "accuracy_study.md lacks '${section}'")
  endif()
endforeach()
# The summary: a table with a line per scenario and estimator.
file(STRINGS ${OUT_DIR}/accuracy_summary.md summary)
list(LENGTH summary summary_lines)
list(GET summary 0 summary_header)
if(summary_lines LESS 4 OR NOT summary_header MATCHES "^\\| scenario \\| estimator \\|")
  message(FATAL_ERROR "accuracy_summary.md is not the expected table")
endif()

# The samples-per-step table (--quick runs samples4).
file(READ ${OUT_DIR}/accuracy_samples.md samples)
foreach(section "# Accuracy study: samples per step" "| estimator | noise/step uT | 4 samples/step |"
                "| turntable | 0.406 |")
  string(FIND "${samples}" "${section}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "accuracy_samples.md lacks '${section}'")
  endif()
endforeach()

# The plots, when gnuplot is there to draw them: PNG files.
find_program(GNUPLOT gnuplot)
if(GNUPLOT)
  foreach(scenario seed axis_ns free)
    set(png ${OUT_DIR}/accuracy_${scenario}.png)
    if(NOT EXISTS ${png})
      message(FATAL_ERROR "gnuplot is installed but ${png} was not written")
    endif()
    file(READ ${png} signature LIMIT 4 HEX)
    if(NOT signature STREQUAL "89504e47")
      message(FATAL_ERROR "${png} is not a PNG file (starts with ${signature})")
    endif()
  endforeach()
endif()
message(STATUS "accuracy_study_quick: ${n} CSV lines, markdown and plots in ${OUT_DIR}")
