# The Python module: the package magcal (python/magcal: __init__.py, the
# stubs) around the extension magcal._magcal (python/src), assembled in
# ${CMAKE_BINARY_DIR}/python so that PYTHONPATH=build/python imports it from
# the build tree, and installed into the interpreter's package folder under
# the prefix (MAGCAL_PYTHON_INSTALL_DIR).

set(MAGCAL_PYTHON_PACKAGE_DIR ${CMAKE_BINARY_DIR}/python/magcal)

pybind11_add_module(magcal_python MODULE
  src/module.cc
  src/arrays.cc
  src/dataset.cc
  src/calibrate.cc
  src/analysis.cc
  src/imu.cc)
set_target_properties(magcal_python PROPERTIES
  OUTPUT_NAME _magcal
  LIBRARY_OUTPUT_DIRECTORY ${MAGCAL_PYTHON_PACKAGE_DIR})
target_link_libraries(magcal_python PRIVATE magcal magcal_json_view)
target_include_directories(magcal_python PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(magcal_python PRIVATE -Wall -Wextra)
endif()

# The pure-Python files of the package, copied beside the extension.
set(MAGCAL_PYTHON_FILES __init__.py __init__.pyi _results.py py.typed)
foreach(f ${MAGCAL_PYTHON_FILES})
  configure_file(magcal/${f} ${MAGCAL_PYTHON_PACKAGE_DIR}/${f} COPYONLY)
endforeach()

# The package folder relative to the prefix, as the interpreter's scheme
# lays it out: lib/python3.11/dist-packages for Debian's python3 (whose
# sys.path holds /usr/local/lib/python3.11/dist-packages, the default prefix
# /usr/local), lib/python3.X/site-packages elsewhere.
execute_process(
  COMMAND ${Python3_EXECUTABLE} -c [=[
import os, sysconfig
scheme = sysconfig.get_default_scheme() if hasattr(sysconfig, "get_default_scheme") else "posix_prefix"
if scheme == "posix_local":
    # Debian's scheme maps the prefix /usr to /usr/local.
    path, base = sysconfig.get_path("platlib", scheme, vars={"platbase": "/usr", "base": "/usr"}), "/usr/local"
else:
    path, base = sysconfig.get_path("platlib", scheme, vars={"platbase": "/p", "base": "/p"}), "/p"
print(os.path.relpath(path, base).replace(os.sep, "/"), end="")
]=]
  OUTPUT_VARIABLE magcal_python_rel_dir RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR magcal_python_rel_dir STREQUAL "")
  set(magcal_python_rel_dir
      ${CMAKE_INSTALL_LIBDIR}/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages)
endif()
set(MAGCAL_PYTHON_INSTALL_DIR ${magcal_python_rel_dir} CACHE STRING
    "Where the Python package magcal is installed, relative to the prefix")

if(MAGCAL_LIBRARY_TYPE STREQUAL "SHARED_LIBRARY")
  # Installed, the extension finds libmagcal in the library folder.
  file(RELATIVE_PATH magcal_python_to_lib
       ${CMAKE_INSTALL_PREFIX}/${MAGCAL_PYTHON_INSTALL_DIR}/magcal
       ${CMAKE_INSTALL_FULL_LIBDIR})
  set_target_properties(magcal_python PROPERTIES
    INSTALL_RPATH "$ORIGIN/${magcal_python_to_lib}")
endif()

if(MAGCAL_INSTALL)
  install(TARGETS magcal_python
    LIBRARY DESTINATION ${MAGCAL_PYTHON_INSTALL_DIR}/magcal COMPONENT python)
  foreach(f ${MAGCAL_PYTHON_FILES})
    install(FILES magcal/${f} DESTINATION ${MAGCAL_PYTHON_INSTALL_DIR}/magcal
            COMPONENT python)
  endforeach()
endif()

if(MAGCAL_BUILD_TESTS)
  # The pytest suite (python/tests) against the build tree's package; it
  # compares with the program, so it needs it.
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import pytest"
                  RESULT_VARIABLE magcal_pytest_rc OUTPUT_QUIET ERROR_QUIET)
  set(magcal_python_env
    PYTHONPATH=${CMAKE_BINARY_DIR}/python
    PYTHONDONTWRITEBYTECODE=1
    MAGCAL_EXAMPLES_DATA_DIR=${PROJECT_SOURCE_DIR}/examples/data)
  if(TARGET magcal_program)
    list(APPEND magcal_python_env MAGCAL_PROGRAM=$<TARGET_FILE:magcal_program>)
  endif()
  if(magcal_pytest_rc EQUAL 0)
    add_test(NAME python_pytest
      COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
              ${CMAKE_CURRENT_SOURCE_DIR}/tests)
    set_tests_properties(python_pytest PROPERTIES
      ENVIRONMENT "${magcal_python_env}" TIMEOUT 600)
  else()
    message(WARNING "magcal: ${Python3_EXECUTABLE} cannot import pytest: no "
                    "python_pytest test (Debian: python3-pytest, which "
                    "scripts/install-deps.sh installs)")
  endif()
  # The example script, as a smoke test.
  add_test(NAME example_python_calibrate_recording
    COMMAND ${Python3_EXECUTABLE}
            ${PROJECT_SOURCE_DIR}/examples/python/calibrate_recording.py
            ${PROJECT_SOURCE_DIR}/examples/data/hmc2003_turntable.csv
            --field 48.5 --plot ${CMAKE_CURRENT_BINARY_DIR}/calibrate_recording.png)
  set_tests_properties(example_python_calibrate_recording PROPERTIES
    ENVIRONMENT "${magcal_python_env}" TIMEOUT 300)
  # The overhead benchmark's script, once (no timing compared): it keeps
  # working.
  add_test(NAME bench_python_overhead_quick
    COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/bench/python_overhead.py --quick)
  set_tests_properties(bench_python_overhead_quick PROPERTIES
    ENVIRONMENT "${magcal_python_env}" TIMEOUT 300)
  # The installed package: `cmake --install` into a staging prefix, then
  # imported from there and used.
  if(MAGCAL_INSTALL)
    add_test(NAME python_installed
      COMMAND ${CMAKE_COMMAND}
        -DPYTHON=${Python3_EXECUTABLE}
        -DBINARY_DIR=${CMAKE_BINARY_DIR}
        -DPREFIX=${CMAKE_CURRENT_BINARY_DIR}/install_test
        -DPACKAGE_DIR=${MAGCAL_PYTHON_INSTALL_DIR}
        -DSAMPLE=${PROJECT_SOURCE_DIR}/examples/data/hmc2003_turntable.csv
        -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/run_installed_test.cmake)
    set_tests_properties(python_installed PROPERTIES TIMEOUT 300)
  endif()
endif()
