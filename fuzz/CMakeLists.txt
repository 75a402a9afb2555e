# libFuzzer targets, built with -DMAGCAL_FUZZ=ON by clang with
# -fsanitize=fuzzer-no-link (plus address,undefined) in CMAKE_CXX_FLAGS, so
# that the library is instrumented for coverage; each target links libFuzzer's
# main with -fsanitize=fuzzer. scripts/fuzz.sh does all of that.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MAGCAL_FUZZ=ON needs clang (libFuzzer); see scripts/fuzz.sh")
endif()
if(NOT TARGET magcal_cli)
  message(FATAL_ERROR "MAGCAL_FUZZ=ON needs MAGCAL_BUILD_CLI=ON (fuzz_calibrate)")
endif()

foreach(target fuzz_csv_reader fuzz_calibrate fuzz_ulog_reader
               fuzz_dataflash_reader)
  add_executable(${target} ${target}.cc)
  target_link_libraries(${target} PRIVATE magcal_cli)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
