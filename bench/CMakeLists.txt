find_package(benchmark REQUIRED)

# The speed suite: every bench/bench_*.cc in one Google Benchmark program.
file(GLOB MAGCAL_BENCH_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cc)
# The pipeline benchmark renders the JSON (src/cli/views/json_view.cc).
if(NOT TARGET magcal_json_view)
  list(FILTER MAGCAL_BENCH_SOURCES EXCLUDE REGEX ".*/bench_pipeline\\.cc$")
endif()
if(MAGCAL_BENCH_SOURCES)
  add_executable(magcal_bench ${MAGCAL_BENCH_SOURCES})
  target_link_libraries(magcal_bench PRIVATE magcal benchmark::benchmark_main)
  if(TARGET magcal_cli)
    target_link_libraries(magcal_bench PRIVATE magcal_cli)
  endif()
  if(TARGET magcal_json_view)
    target_link_libraries(magcal_bench PRIVATE magcal_json_view)
  endif()
  target_include_directories(magcal_bench PRIVATE ${PROJECT_SOURCE_DIR}/src)
endif()

# The accuracy-vs-noise study (issue 5): Monte Carlo of the estimators next
# to the Cramer-Rao bound. Run it by hand for the full grid; ctest runs the
# quick mode and checks its outputs.
# Its sources are in accuracy/: scenarios, estimators, the runner, the
# writers and main.cc (the options, with CLI11).
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
add_executable(magcal_accuracy_study
  accuracy/scenarios.cc
  accuracy/estimators.cc
  accuracy/runner.cc
  accuracy/writers.cc
  accuracy/main.cc)
target_link_libraries(magcal_accuracy_study PRIVATE magcal CLI11::CLI11 Threads::Threads)
target_include_directories(magcal_accuracy_study PRIVATE
  ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(magcal_accuracy_study PRIVATE -Wall -Wextra)
endif()
# The joint magnetometer-accelerometer fit against its bound (issue 30).
add_executable(magcal_imu_study imu_study.cc)
target_link_libraries(magcal_imu_study PRIVATE magcal CLI11::CLI11)
# The joint fit's test truth (header only), shared with the tests.
target_include_directories(magcal_imu_study PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../tests)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(magcal_imu_study PRIVATE -Wall -Wextra)
endif()
if(MAGCAL_BUILD_TESTS)
  add_test(NAME imu_study_quick
    COMMAND magcal_imu_study --quick --out ${CMAKE_CURRENT_BINARY_DIR}/imu_study_quick)
  set_tests_properties(imu_study_quick PROPERTIES TIMEOUT 120)
  add_test(NAME accuracy_study_quick
    COMMAND ${CMAKE_COMMAND}
      -DPROGRAM=$<TARGET_FILE:magcal_accuracy_study>
      -DOUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/accuracy_study_quick
      -P ${CMAKE_CURRENT_SOURCE_DIR}/check_accuracy_study.cmake)
  set_tests_properties(accuracy_study_quick PROPERTIES TIMEOUT 120)
endif()
