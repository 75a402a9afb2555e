# Whether to build the Python module (python/), and with which interpreter.
#
# MAGCAL_BUILD_PYTHON: AUTO (the default of the top project) builds the
# module where pybind11, the Python headers and numpy are found (Debian 12:
# pybind11-dev, python3-dev, python3-numpy, which scripts/install-deps.sh
# installs) and warns, saying what is missing, where they are not; ON makes
# their absence an error; OFF (the default as a subproject) skips the
# module. The result is MAGCAL_PYTHON (ON/OFF). The configure step names the
# interpreter chosen.
#
# The interpreter: Python3_EXECUTABLE where given (-DPython3_EXECUTABLE=...).
# Otherwise the python3 on the PATH and then the system's /usr/bin/python3,
# the first that imports numpy (and pytest too, where the tests are built and
# one of them does): an interpreter earlier on the PATH without numpy (pyenv,
# a virtual environment without it) is passed over for the one Debian's
# packages belong to. The choice is kept in the cache (Python3_EXECUTABLE);
# the pytest suite runs with the same interpreter.

set(MAGCAL_PYTHON_FOUND OFF)
set(magcal_python_why "")
if(MAGCAL_MASTER_PROJECT)
  set(magcal_python_default AUTO)
else()
  set(magcal_python_default OFF)  # as a subproject only where asked for
endif()
set(MAGCAL_BUILD_PYTHON ${magcal_python_default} CACHE STRING
    "Build the Python module: ON, OFF, or AUTO (where pybind11, the Python headers and numpy are found)")
set_property(CACHE MAGCAL_BUILD_PYTHON PROPERTY STRINGS AUTO ON OFF)
if(MAGCAL_BUILD_PYTHON STREQUAL "AUTO" OR MAGCAL_BUILD_PYTHON)
  if(Python3_EXECUTABLE)
    set(magcal_python_candidates ${Python3_EXECUTABLE})
  else()
    set(magcal_python_candidates)
    find_program(MAGCAL_PATH_PYTHON3 python3)
    if(MAGCAL_PATH_PYTHON3)
      list(APPEND magcal_python_candidates ${MAGCAL_PATH_PYTHON3})
    endif()
    unset(MAGCAL_PATH_PYTHON3 CACHE)  # searched afresh at each configure
    if(EXISTS /usr/bin/python3)
      list(APPEND magcal_python_candidates /usr/bin/python3)
    endif()
    list(REMOVE_DUPLICATES magcal_python_candidates)
  endif()
  set(magcal_with_numpy "")
  set(magcal_with_pytest "")
  foreach(candidate ${magcal_python_candidates})
    execute_process(COMMAND ${candidate} -c "import numpy"
                    RESULT_VARIABLE magcal_numpy_rc OUTPUT_QUIET ERROR_QUIET)
    if(NOT magcal_numpy_rc EQUAL 0)
      list(APPEND magcal_python_why "${candidate} cannot import numpy")
      continue()
    endif()
    if(NOT magcal_with_numpy)
      set(magcal_with_numpy ${candidate})
    endif()
    execute_process(COMMAND ${candidate} -c "import pytest"
                    RESULT_VARIABLE magcal_pytest_rc OUTPUT_QUIET ERROR_QUIET)
    if(magcal_pytest_rc EQUAL 0 AND NOT magcal_with_pytest)
      set(magcal_with_pytest ${candidate})
    endif()
  endforeach()
  set(magcal_python_chosen ${magcal_with_numpy})
  if(MAGCAL_BUILD_TESTS AND magcal_with_pytest)
    set(magcal_python_chosen ${magcal_with_pytest})
  endif()
  if(NOT magcal_python_candidates)
    list(APPEND magcal_python_why "no python3 on the PATH nor /usr/bin/python3")
  endif()
  if(magcal_python_chosen)
    set(Python3_EXECUTABLE ${magcal_python_chosen} CACHE FILEPATH
        "The Python interpreter the magcal module is built for")
    find_package(Python3 3.6 COMPONENTS Interpreter Development.Module NumPy QUIET)
    if(NOT Python3_FOUND)
      list(APPEND magcal_python_why
           "${Python3_EXECUTABLE}: its headers (Development.Module) or numpy's were not found")
    else()
      find_package(pybind11 2.6 CONFIG QUIET)
      if(pybind11_FOUND)
        set(MAGCAL_PYTHON_FOUND ON)
      else()
        list(APPEND magcal_python_why "pybind11 (its CMake package) was not found")
      endif()
    endif()
  endif()
endif()

string(REPLACE ";" "; " magcal_python_why "${magcal_python_why}")
if(MAGCAL_BUILD_PYTHON STREQUAL "AUTO")
  set(MAGCAL_PYTHON ${MAGCAL_PYTHON_FOUND})
  if(NOT MAGCAL_PYTHON_FOUND)
    message(WARNING "magcal: no Python module: ${magcal_python_why}. Debian: "
                    "scripts/install-deps.sh installs pybind11-dev python3-dev "
                    "python3-numpy; or -DPython3_EXECUTABLE=an interpreter with numpy "
                    "(-DMAGCAL_BUILD_PYTHON=OFF: build without it, and no warning)")
  endif()
elseif(MAGCAL_BUILD_PYTHON)
  if(NOT MAGCAL_PYTHON_FOUND)
    message(FATAL_ERROR
      "MAGCAL_BUILD_PYTHON is ON but the Python module cannot be built: "
      "${magcal_python_why}. Debian: scripts/install-deps.sh (pybind11-dev "
      "python3-dev python3-numpy), or -DPython3_EXECUTABLE=an interpreter with "
      "numpy, or -DMAGCAL_BUILD_PYTHON=OFF")
  endif()
  set(MAGCAL_PYTHON ON)
else()
  set(MAGCAL_PYTHON OFF)
endif()
if(MAGCAL_PYTHON)
  message(STATUS "magcal: Python module for ${Python3_EXECUTABLE} "
                 "(Python ${Python3_VERSION}, numpy ${Python3_NumPy_VERSION}, "
                 "pybind11 ${pybind11_VERSION}); from the build tree: "
                 "PYTHONPATH=${CMAKE_BINARY_DIR}/python ${Python3_EXECUTABLE}")
endif()
