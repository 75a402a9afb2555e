find_package(GTest REQUIRED)
find_package(ZLIB REQUIRED)  # the tests' PNG reader
include(GoogleTest)

# One test program from every test_*.cc in the folders that mirror src/
# (core, io, estimators, diagnostics, design, pipeline, cli): each file a module.
file(GLOB_RECURSE MAGCAL_TEST_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/*/test_*.cc)
add_executable(magcal_tests ${MAGCAL_TEST_SOURCES})
target_link_libraries(magcal_tests PRIVATE magcal Ceres::ceres GTest::gtest_main
                                           GTest::gmock ZLIB::ZLIB)
if(TARGET magcal_cli)
  target_link_libraries(magcal_tests PRIVATE magcal_cli)
endif()
target_include_directories(magcal_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                                ${PROJECT_SOURCE_DIR}/src)
# The real recordings (never copied into the project); the tests that read
# them skip where the folder is absent.
get_filename_component(MAGCAL_DEFAULT_DATA_DIR
  ${PROJECT_SOURCE_DIR}/../shared/data ABSOLUTE)
set(MAGCAL_DATA_DIR ${MAGCAL_DEFAULT_DATA_DIR} CACHE PATH
    "The folder of real recordings the tests read")
get_filename_component(MAGCAL_SHARED_DATA_DIR ${MAGCAL_DATA_DIR} ABSOLUTE
                       BASE_DIR ${PROJECT_SOURCE_DIR})
target_compile_definitions(magcal_tests PRIVATE
  MAGCAL_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  MAGCAL_SHARED_DATA_DIR="${MAGCAL_SHARED_DATA_DIR}"
  MAGCAL_EXAMPLES_DATA_DIR="${PROJECT_SOURCE_DIR}/examples/data"
  MAGCAL_MAGNETIC_DATA_DIR="${PROJECT_SOURCE_DIR}/data/magnetic"
  MAGCAL_PROGRAM="$<TARGET_FILE:magcal_program>")
gtest_discover_tests(magcal_tests DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT 600)

# The World Magnetic Model's coefficients in GeographicLib's format
# (data/magnetic) are what scripts/wmm_to_geographiclib.py makes of NOAA's
# WMM2025.COF: rerun it and compare the bytes.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME wmm_conversion
    COMMAND ${CMAKE_COMMAND}
      -DPYTHON=${Python3_EXECUTABLE}
      -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
      -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/wmm_conversion
      -P ${CMAKE_CURRENT_SOURCE_DIR}/check_wmm_conversion.cmake)
endif()

# The installed package, consumed with find_package(magcal) by a tiny
# project (tests/consumer): install this build to a staging prefix,
# configure, build and run the consumer (and, if installed, the program).
if(MAGCAL_INSTALL)
  add_test(NAME consumer_find_package
    COMMAND ${CMAKE_COMMAND}
      -DMODE=installed
      -DMAGCAL_BINARY_DIR=${PROJECT_BINARY_DIR}
      -DMAGCAL_LIBRARY_TYPE=${MAGCAL_LIBRARY_TYPE}
      -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
      -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer
      -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.cmake)
  set_tests_properties(consumer_find_package PROPERTIES TIMEOUT 900)
endif()

# magcal as a subproject (tests/subproject: add_subdirectory of this source
# tree), built shared: the parent's build type and output directory stay
# its own, its program runs against libmagcal.so from the build tree; the
# parent installs magcal to a staging prefix. Then the consumer is built
# against that shared package with Ceres unfindable: it needs Eigen only.
# One more compile of the library (a few minutes on two cores), shared by
# both tests through the fixture.
set(MAGCAL_SUBPROJECT_ARGS
  -DMAGCAL_SOURCE_DIR=${PROJECT_SOURCE_DIR}
  -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
  -DSUBPROJECT_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/subproject
  -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/subproject
  -DGENERATOR=${CMAKE_GENERATOR}
  -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
  -DMAKE_PROGRAM=${CMAKE_MAKE_PROGRAM})
if(CMAKE_CXX_COMPILER_LAUNCHER)
  list(APPEND MAGCAL_SUBPROJECT_ARGS
    -DCXX_COMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER})
endif()
add_test(NAME subproject_shared
  COMMAND ${CMAKE_COMMAND} -DMODE=subproject ${MAGCAL_SUBPROJECT_ARGS}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.cmake)
add_test(NAME consumer_find_package_shared
  COMMAND ${CMAKE_COMMAND} -DMODE=shared ${MAGCAL_SUBPROJECT_ARGS}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.cmake)
set_tests_properties(subproject_shared PROPERTIES TIMEOUT 1800
  FIXTURES_SETUP magcal_shared_package)
set_tests_properties(consumer_find_package_shared PROPERTIES TIMEOUT 900
  FIXTURES_REQUIRED magcal_shared_package)
