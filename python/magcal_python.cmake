# Whether to build the Python module (python/), and with which interpreter.
#
# MAGCAL_BUILD_PYTHON defaults to ON where pybind11, the Python headers and
# numpy are found (Debian 12: pybind11-dev, python3-dev, python3-numpy), OFF
# elsewhere and as a subproject; ON given where they are missing is an error.
#
# The interpreter: Python3_EXECUTABLE where given. Otherwise the first of
# the system's /usr/bin/python3 and the python3 on the PATH that imports
# numpy, so that an interpreter earlier on the PATH without numpy (pyenv,
# a virtual environment) is passed over for the one the packages belong to.

set(MAGCAL_PYTHON_FOUND OFF)
# As a subproject the module is off unless asked for: no search then.
if((NOT DEFINED MAGCAL_BUILD_PYTHON AND MAGCAL_MASTER_PROJECT) OR MAGCAL_BUILD_PYTHON)
  if(NOT Python3_EXECUTABLE)
    set(magcal_python_candidates)
    if(EXISTS /usr/bin/python3)
      list(APPEND magcal_python_candidates /usr/bin/python3)
    endif()
    find_program(MAGCAL_PATH_PYTHON3 python3)
    if(MAGCAL_PATH_PYTHON3)
      list(APPEND magcal_python_candidates ${MAGCAL_PATH_PYTHON3})
    endif()
    foreach(candidate ${magcal_python_candidates})
      execute_process(COMMAND ${candidate} -c "import numpy"
                      RESULT_VARIABLE magcal_numpy_rc OUTPUT_QUIET ERROR_QUIET)
      if(magcal_numpy_rc EQUAL 0)
        set(Python3_EXECUTABLE ${candidate} CACHE FILEPATH
            "The Python interpreter the magcal module is built for")
        break()
      endif()
    endforeach()
  endif()
  if(Python3_EXECUTABLE)
    find_package(Python3 COMPONENTS Interpreter Development.Module NumPy QUIET)
    if(Python3_FOUND)
      find_package(pybind11 2.6 CONFIG QUIET)
      if(pybind11_FOUND)
        set(MAGCAL_PYTHON_FOUND ON)
      endif()
    endif()
  endif()
endif()

if(MAGCAL_MASTER_PROJECT)
  set(magcal_python_default ${MAGCAL_PYTHON_FOUND})
else()
  set(magcal_python_default OFF)
endif()
option(MAGCAL_BUILD_PYTHON
       "Build the Python module (pybind11, Python headers, numpy)"
       ${magcal_python_default})
if(MAGCAL_BUILD_PYTHON AND NOT MAGCAL_PYTHON_FOUND)
  message(FATAL_ERROR
    "MAGCAL_BUILD_PYTHON is ON but pybind11, the Python headers or numpy "
    "were not found for '${Python3_EXECUTABLE}' (Debian: pybind11-dev "
    "python3-dev python3-numpy; or give -DPython3_EXECUTABLE=...)")
endif()
if(MAGCAL_BUILD_PYTHON)
  message(STATUS "magcal: Python module for ${Python3_EXECUTABLE} "
                 "(Python ${Python3_VERSION}, numpy ${Python3_NumPy_VERSION})")
elseif(MAGCAL_MASTER_PROJECT)
  message(STATUS "magcal: no Python module (pybind11, Python headers or numpy not found)")
endif()
