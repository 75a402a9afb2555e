find_package(benchmark REQUIRED)

# The speed suite: every bench/bench_*.cc in one Google Benchmark program.
file(GLOB MAGCAL_BENCH_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cc)
if(MAGCAL_BENCH_SOURCES)
  add_executable(magcal_bench ${MAGCAL_BENCH_SOURCES})
  target_link_libraries(magcal_bench PRIVATE magcal benchmark::benchmark_main)
  if(TARGET magcal_cli)
    target_link_libraries(magcal_bench PRIVATE magcal_cli)
  endif()
  target_include_directories(magcal_bench PRIVATE ${PROJECT_SOURCE_DIR}/src)
endif()
