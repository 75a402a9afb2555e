# The installed Python package: `cmake --install BINARY_DIR --prefix PREFIX`
# (everything, as a user installs it: the library, the program and the
# package beside them), then PYTHON imports magcal from PREFIX/PACKAGE_DIR
# (and not from the build tree) and calibrates SAMPLE.
#
# Variables: PYTHON, BINARY_DIR, PREFIX, PACKAGE_DIR (relative to the
# prefix), SAMPLE.

function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc})")
  endif()
endfunction()

file(REMOVE_RECURSE ${PREFIX})
run("installing into ${PREFIX}"
    ${CMAKE_COMMAND} --install ${BINARY_DIR} --prefix ${PREFIX})
set(package ${PREFIX}/${PACKAGE_DIR}/magcal)
foreach(f __init__.py __init__.pyi _results.py py.typed)
  if(NOT EXISTS ${package}/${f})
    message(FATAL_ERROR "${package}/${f} was not installed")
  endif()
endforeach()
file(GLOB extension ${package}/_magcal*.so)
if(NOT extension)
  message(FATAL_ERROR "no extension _magcal*.so installed in ${package}")
endif()

set(script [=[
import os, sys
import magcal
here = os.path.realpath(os.path.dirname(magcal.__file__))
want = os.path.realpath(sys.argv[1])
assert here == want, f"magcal imported from {here}, not the installed {want}"
r = magcal.calibrate(magcal.Dataset.from_csv(sys.argv[2]), field=48.5)
assert r.calibration is not None, r.no_calibration_reason
print("installed magcal:", here, r.calibration.method, r.calibration.offset)
]=])
# Only the installed package on the path (run from the prefix: python -c
# puts the working directory first on sys.path).
run("importing the installed package"
    ${CMAKE_COMMAND} -E env PYTHONPATH=${PREFIX}/${PACKAGE_DIR}
    ${PYTHON} -c "${script}" ${package} ${SAMPLE}
    WORKING_DIRECTORY ${PREFIX})
