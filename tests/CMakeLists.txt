find_package(GTest REQUIRED)
find_package(ZLIB REQUIRED)  # the tests' PNG reader
include(GoogleTest)

# One test program from every tests/test_*.cc: each file a module.
file(GLOB MAGCAL_TEST_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cc)
add_executable(magcal_tests ${MAGCAL_TEST_SOURCES})
target_link_libraries(magcal_tests PRIVATE magcal Ceres::ceres GTest::gtest_main
                                           GTest::gmock ZLIB::ZLIB)
if(TARGET magcal_cli)
  target_link_libraries(magcal_tests PRIVATE magcal_cli)
endif()
target_include_directories(magcal_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                                ${PROJECT_SOURCE_DIR}/src)
get_filename_component(MAGCAL_SHARED_DATA_DIR
  ${PROJECT_SOURCE_DIR}/../shared/data ABSOLUTE)
target_compile_definitions(magcal_tests PRIVATE
  MAGCAL_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  MAGCAL_SHARED_DATA_DIR="${MAGCAL_SHARED_DATA_DIR}"
  MAGCAL_EXAMPLES_DATA_DIR="${PROJECT_SOURCE_DIR}/examples/data"
  MAGCAL_PROGRAM="$<TARGET_FILE:magcal_program>")
gtest_discover_tests(magcal_tests DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT 600)

# The installed package, consumed with find_package(magcal) by a tiny
# project: install to a staging prefix, configure, build and run it.
add_test(NAME consumer_find_package
  COMMAND ${CMAKE_COMMAND}
    -DMAGCAL_BINARY_DIR=${PROJECT_BINARY_DIR}
    -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.cmake)
set_tests_properties(consumer_find_package PROPERTIES TIMEOUT 900)
