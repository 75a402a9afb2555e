# A parent project that builds magcal from source with add_subdirectory and
# installs it (tests/consumer/run_consumer_test.cmake, MODE=subproject).
cmake_minimum_required(VERSION 3.16)
project(magcal_parent LANGUAGES CXX)

# Settings of the parent's own, which magcal must leave alone.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/parent_bin)
set(parent_build_type "$CACHE{CMAKE_BUILD_TYPE}")
# The parent ships magcal (built shared here): it turns its install rules on.
set(MAGCAL_INSTALL ON)

add_subdirectory(${MAGCAL_SOURCE_DIR} magcal)

if(NOT "$CACHE{CMAKE_BUILD_TYPE}" STREQUAL "${parent_build_type}" OR
   NOT "${CMAKE_BUILD_TYPE}" STREQUAL "${parent_build_type}")
  message(FATAL_ERROR "magcal changed the parent's CMAKE_BUILD_TYPE "
                      "('${parent_build_type}' -> '${CMAKE_BUILD_TYPE}')")
endif()
get_directory_property(magcal_runtime_dir DIRECTORY ${MAGCAL_SOURCE_DIR}
                       DEFINITION CMAKE_RUNTIME_OUTPUT_DIRECTORY)
if(NOT magcal_runtime_dir STREQUAL CMAKE_RUNTIME_OUTPUT_DIRECTORY)
  message(FATAL_ERROR "magcal changed CMAKE_RUNTIME_OUTPUT_DIRECTORY "
                      "('${CMAKE_RUNTIME_OUTPUT_DIRECTORY}' -> "
                      "'${magcal_runtime_dir}')")
endif()
foreach(target magcal_program magcal_tests)
  if(TARGET ${target})
    message(FATAL_ERROR "magcal as a subproject built ${target}")
  endif()
endforeach()
get_target_property(magcal_type magcal::magcal TYPE)
if(BUILD_SHARED_LIBS AND NOT magcal_type STREQUAL "SHARED_LIBRARY")
  message(FATAL_ERROR "BUILD_SHARED_LIBS=ON built magcal as ${magcal_type}")
endif()

add_executable(parent ${CMAKE_CURRENT_SOURCE_DIR}/../consumer/main.cc)
target_link_libraries(parent PRIVATE magcal::magcal)
