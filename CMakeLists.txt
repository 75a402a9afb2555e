cmake_minimum_required(VERSION 3.16)
project(magcal VERSION 0.1.0 LANGUAGES CXX)

# magcal as the top project builds its program, tests, examples and
# benchmarks; as a subproject only the library.
if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  set(MAGCAL_MASTER_PROJECT ON)
else()
  set(MAGCAL_MASTER_PROJECT OFF)
endif()

option(MAGCAL_BUILD_CLI "Build the magcal program" ${MAGCAL_MASTER_PROJECT})
option(MAGCAL_BUILD_TESTS "Build the tests" ${MAGCAL_MASTER_PROJECT})
option(MAGCAL_BUILD_EXAMPLES "Build the examples" ${MAGCAL_MASTER_PROJECT})
option(MAGCAL_BUILD_BENCH "Build the benchmarks" ${MAGCAL_MASTER_PROJECT})
option(MAGCAL_FUZZ "Build libFuzzer targets (clang only)" OFF)
# MAGCAL_BUILD_PYTHON (the Python module, python/: AUTO, ON, OFF) is in python/magcal_python.cmake:
# AUTO by default, on where pybind11, the Python headers and numpy are found.
# The install rules (library, headers, package config, program). Off as a
# subproject: the parent usually links magcal into its own targets and
# installs those; a parent that ships magcal itself (e.g. shared) turns it on.
option(MAGCAL_INSTALL "Install magcal and its CMake package"
       ${MAGCAL_MASTER_PROJECT})

# A parent project's build type and output directories are its own.
if(MAGCAL_MASTER_PROJECT)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres 2.0 REQUIRED)

include(GNUInstallDirs)

# The library: every source under src/ but the program's (src/cli/).
file(GLOB_RECURSE MAGCAL_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
list(FILTER MAGCAL_SOURCES EXCLUDE REGEX "/src/cli/")
# Static by default; shared (libmagcal.so) with BUILD_SHARED_LIBS=ON.
add_library(magcal ${MAGCAL_SOURCES})
add_library(magcal::magcal ALIAS magcal)
target_compile_features(magcal PUBLIC cxx_std_17)
set_target_properties(magcal PROPERTIES CXX_EXTENSIONS OFF
                                        POSITION_INDEPENDENT_CODE ON
                                        VERSION ${PROJECT_VERSION}
                                        SOVERSION ${PROJECT_VERSION_MAJOR})
get_target_property(MAGCAL_LIBRARY_TYPE magcal TYPE)
target_include_directories(magcal
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
find_package(Threads REQUIRED)  # the fit's bootstrap refits run on threads
target_link_libraries(magcal PUBLIC Eigen3::Eigen PRIVATE Ceres::ceres Threads::Threads)
# The World Magnetic Model's evaluation (src/core/geomagnetic.cc): Debian's
# libgeographiclib-dev, which has no CMake package of its own to find.
find_path(GEOGRAPHICLIB_INCLUDE_DIR GeographicLib/MagneticModel.hpp)
find_library(GEOGRAPHICLIB_LIBRARY NAMES GeographicLib Geographic)
if(NOT GEOGRAPHICLIB_INCLUDE_DIR OR NOT GEOGRAPHICLIB_LIBRARY)
  message(FATAL_ERROR "GeographicLib not found: install libgeographiclib-dev "
                      "(scripts/install-deps.sh)")
endif()
target_include_directories(magcal SYSTEM PRIVATE ${GEOGRAPHICLIB_INCLUDE_DIR})
target_link_libraries(magcal PRIVATE ${GEOGRAPHICLIB_LIBRARY})
# Its coefficients (data/magnetic, README there): read from the installed
# share/magcal/magnetic, else from this source tree's copy.
set_source_files_properties(src/core/geomagnetic.cc PROPERTIES
  COMPILE_DEFINITIONS
  "MAGCAL_MAGNETIC_INSTALL_DIR=\"${CMAKE_INSTALL_FULL_DATADIR}/magcal/magnetic\";MAGCAL_MAGNETIC_SOURCE_DIR=\"${CMAKE_CURRENT_SOURCE_DIR}/data/magnetic\"")
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(magcal PRIVATE -Wall -Wextra)
endif()

if(MAGCAL_INSTALL)
  install(TARGETS magcal EXPORT magcalTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY include/magcal DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(FILES data/magnetic/wmm2025.wmm data/magnetic/wmm2025.wmm.cof
                data/magnetic/README.md
    DESTINATION ${CMAKE_INSTALL_DATADIR}/magcal/magnetic)
  install(EXPORT magcalTargets NAMESPACE magcal::
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/magcal)
  # The package config finds Ceres and Threads only for a static magcal,
  # whose link line needs them; a shared one hides them.
  if(MAGCAL_LIBRARY_TYPE STREQUAL "STATIC_LIBRARY")
    set(MAGCAL_STATIC ON)
  else()
    set(MAGCAL_STATIC OFF)
  endif()
  include(CMakePackageConfigHelpers)
  configure_package_config_file(cmake/magcalConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/magcalConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/magcal)
  write_basic_package_version_file(
    ${CMAKE_CURRENT_BINARY_DIR}/magcalConfigVersion.cmake
    COMPATIBILITY SameMajorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/magcalConfig.cmake
                ${CMAKE_CURRENT_BINARY_DIR}/magcalConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/magcal)
endif()

include(python/magcal_python.cmake)  # sets MAGCAL_PYTHON

# The JSON view of the pipeline's results (src/cli/views/json_view.cc, the
# README's contract): one internal library, linked by the program and the
# Python module, so that both give the same JSON.
set(MAGCAL_JSON_VIEW_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/cli/views/json_view.cc
                             ${CMAKE_CURRENT_SOURCE_DIR}/src/cli/views/format.cc)
if(MAGCAL_BUILD_CLI OR MAGCAL_PYTHON)
  find_package(nlohmann_json 3 REQUIRED)
  add_library(magcal_json_view STATIC ${MAGCAL_JSON_VIEW_SOURCES})
  set_target_properties(magcal_json_view PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_include_directories(magcal_json_view PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(magcal_json_view PUBLIC magcal nlohmann_json::nlohmann_json)
endif()

if(MAGCAL_BUILD_CLI)
  find_package(CLI11 REQUIRED)
  file(GLOB_RECURSE MAGCAL_CLI_SOURCES CONFIGURE_DEPENDS
    ${CMAKE_CURRENT_SOURCE_DIR}/src/cli/*.cc)
  # The program's code, as a library so that tests and the fuzzers can call
  # the same pipeline.
  list(FILTER MAGCAL_CLI_SOURCES EXCLUDE REGEX ".*/cli/main\\.cc$")
  list(REMOVE_ITEM MAGCAL_CLI_SOURCES ${MAGCAL_JSON_VIEW_SOURCES})
  add_library(magcal_cli STATIC ${MAGCAL_CLI_SOURCES})
  target_include_directories(magcal_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(magcal_cli PUBLIC magcal magcal_json_view
                                          nlohmann_json::nlohmann_json CLI11::CLI11)
  add_executable(magcal_program src/cli/main.cc)
  set_target_properties(magcal_program PROPERTIES OUTPUT_NAME magcal)
  target_link_libraries(magcal_program PRIVATE magcal_cli)
  if(MAGCAL_LIBRARY_TYPE STREQUAL "SHARED_LIBRARY")
    # Installed, the program finds libmagcal beside it, wherever the prefix
    # is (the build tree's RPATH is CMake's default).
    file(RELATIVE_PATH MAGCAL_BIN_TO_LIB ${CMAKE_INSTALL_FULL_BINDIR}
                                         ${CMAKE_INSTALL_FULL_LIBDIR})
    set_target_properties(magcal_program PROPERTIES
      INSTALL_RPATH "$ORIGIN/${MAGCAL_BIN_TO_LIB}")
  endif()
  if(MAGCAL_INSTALL)
    install(TARGETS magcal_program RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endif()

if(MAGCAL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MAGCAL_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(MAGCAL_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(MAGCAL_FUZZ)
  add_subdirectory(fuzz)
endif()
if(MAGCAL_PYTHON)
  add_subdirectory(python)
endif()
