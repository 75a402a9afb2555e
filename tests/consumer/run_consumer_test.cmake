# The consumer tests of the installed package and of magcal as a subproject.
#
# MODE=installed: installs the build MAGCAL_BINARY_DIR into a staging prefix,
#   builds the consumer project (CONSUMER_SOURCE_DIR) against it with
#   find_package(magcal REQUIRED) and runs it, and the installed program
#   when there is one. A shared magcal is consumed with Ceres unfindable.
# MODE=subproject: configures the parent project SUBPROJECT_SOURCE_DIR, which
#   adds MAGCAL_SOURCE_DIR with add_subdirectory, with BUILD_SHARED_LIBS=ON
#   and no build type; builds it, runs its program from the build tree and
#   installs it (magcal's shared package) into WORK_DIR/stage.
# MODE=shared: builds the consumer against that staging prefix with Ceres
#   and Threads unfindable (the shared package needs Eigen only) and runs it.
#
# GENERATOR, MAKE_PROGRAM, CXX_COMPILER and CXX_COMPILER_LAUNCHER (optional,
# e.g. ccache) are passed on to the builds this script configures.

function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc})")
  endif()
endfunction()

set(configure_args)
if(GENERATOR)
  list(APPEND configure_args -G ${GENERATOR})
endif()
if(MAKE_PROGRAM)
  list(APPEND configure_args -DCMAKE_MAKE_PROGRAM=${MAKE_PROGRAM})
endif()
if(CXX_COMPILER)
  list(APPEND configure_args -DCMAKE_CXX_COMPILER=${CXX_COMPILER})
endif()
if(CXX_COMPILER_LAUNCHER)
  list(APPEND configure_args
       -DCMAKE_CXX_COMPILER_LAUNCHER=${CXX_COMPILER_LAUNCHER})
endif()
cmake_host_system_information(RESULT jobs QUERY NUMBER_OF_LOGICAL_CORES)

# The installed public headers must not include Ceres.
function(check_headers prefix)
  file(GLOB_RECURSE headers ${prefix}/include/magcal/*.h)
  if(NOT headers)
    message(FATAL_ERROR "no headers installed in ${prefix}/include/magcal")
  endif()
  foreach(header ${headers})
    file(STRINGS ${header} lines REGEX "^[ \t]*#[ \t]*include[ \t]*[<\"]ceres/")
    if(lines)
      message(FATAL_ERROR "${header} includes Ceres: ${lines}")
    endif()
  endforeach()
endfunction()

# Configures, builds and runs the consumer against the package in prefix;
# extra arguments go to its configure step.
function(build_consumer prefix build)
  run("configuring the consumer"
      ${CMAKE_COMMAND} -S ${CONSUMER_SOURCE_DIR} -B ${build} ${configure_args}
      -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release ${ARGN})
  run("building the consumer" ${CMAKE_COMMAND} --build ${build})
  run("the consumer" ${build}/consumer)
endfunction()

# What makes a shared package's consumer prove that it needs Eigen only.
set(no_ceres -DCMAKE_DISABLE_FIND_PACKAGE_Ceres=ON
             -DCMAKE_DISABLE_FIND_PACKAGE_Threads=ON)

if(MODE STREQUAL "installed")
  set(prefix ${WORK_DIR}/stage)
  file(REMOVE_RECURSE ${WORK_DIR})
  run("installing to the staging prefix"
      ${CMAKE_COMMAND} --install ${MAGCAL_BINARY_DIR} --prefix ${prefix})
  check_headers(${prefix})
  if(MAGCAL_LIBRARY_TYPE STREQUAL "SHARED_LIBRARY")
    build_consumer(${prefix} ${WORK_DIR}/build ${no_ceres})
  else()
    build_consumer(${prefix} ${WORK_DIR}/build)
  endif()
  # The installed program finds its libraries (a shared magcal by its
  # install RPATH).
  if(EXISTS ${prefix}/bin/magcal)
    run("the installed magcal --help" ${prefix}/bin/magcal --help
        OUTPUT_QUIET)
  endif()
elseif(MODE STREQUAL "subproject")
  set(build ${WORK_DIR}/parent)
  set(prefix ${WORK_DIR}/stage)
  file(REMOVE_RECURSE ${WORK_DIR})
  run("configuring the parent project"
      ${CMAKE_COMMAND} -S ${SUBPROJECT_SOURCE_DIR} -B ${build}
      ${configure_args} -DMAGCAL_SOURCE_DIR=${MAGCAL_SOURCE_DIR}
      -DBUILD_SHARED_LIBS=ON)
  run("building the parent project"
      ${CMAKE_COMMAND} --build ${build} --parallel ${jobs})
  # The parent's program lands in the parent's output directory and finds
  # libmagcal.so in the build tree.
  run("the parent's program" ${build}/parent_bin/parent)
  run("installing the parent project"
      ${CMAKE_COMMAND} --install ${build} --prefix ${prefix})
  file(GLOB shared_libs ${prefix}/lib*/libmagcal.so*)
  file(GLOB static_libs ${prefix}/lib*/libmagcal.a)
  if(NOT shared_libs OR static_libs)
    message(FATAL_ERROR "${prefix} holds no shared magcal only: "
                        "'${shared_libs}' '${static_libs}'")
  endif()
  check_headers(${prefix})
elseif(MODE STREQUAL "shared")
  set(prefix ${WORK_DIR}/stage)
  if(NOT EXISTS ${prefix}/include/magcal/magcal.h)
    message(FATAL_ERROR "no shared package in ${prefix} (subproject_shared)")
  endif()
  file(REMOVE_RECURSE ${WORK_DIR}/consumer)
  build_consumer(${prefix} ${WORK_DIR}/consumer ${no_ceres})
else()
  message(FATAL_ERROR "MODE must be installed, subproject or shared")
endif()
