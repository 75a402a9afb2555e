# Reruns scripts/wmm_to_geographiclib.py on data/magnetic/WMM2025.COF into
# WORK_DIR and compares its two files with the committed ones, byte for byte.
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})
execute_process(
  COMMAND ${PYTHON} ${SOURCE_DIR}/scripts/wmm_to_geographiclib.py
          ${SOURCE_DIR}/data/magnetic/WMM2025.COF ${WORK_DIR} wmm2025
  RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "wmm_to_geographiclib.py failed (${rc})")
endif()
foreach(f wmm2025.wmm wmm2025.wmm.cof)
  file(SHA256 ${WORK_DIR}/${f} made)
  file(SHA256 ${SOURCE_DIR}/data/magnetic/${f} committed)
  if(NOT made STREQUAL committed)
    message(FATAL_ERROR "data/magnetic/${f} is not what the script makes of "
                        "WMM2025.COF: rerun it")
  endif()
endforeach()
# NOAA's files are the ones their recorded hashes name (data/magnetic/README.md).
file(SHA256 ${SOURCE_DIR}/data/magnetic/WMM2025.COF cof)
file(SHA256 ${SOURCE_DIR}/data/magnetic/WMM2025_TestValues.txt values)
if(NOT cof STREQUAL "06791cd95faba7bdf4a709808f2715a53fe689b29c23b9886bc2196fa9b3eb13"
   OR NOT values STREQUAL "e6975b093dddeb6153e0b23cc418425c438167e7c5b1dd795da379cb654f5819")
  message(FATAL_ERROR "data/magnetic: NOAA's files differ from the hashes "
                      "their README records")
endif()
message(STATUS "wmm_conversion: the committed files are the script's output")
