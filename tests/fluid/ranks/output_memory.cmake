# The fluid's output on several ranks gathers no whole field on any rank (tests/fluid/mpi.cmake):
# plexus run SCENE (REPLACE: pairs "from=>to", comma separated) with --fluid-ranks n for each n of
# RANKS; at the end each rank's largest field buffers of the output, as plexus-fluid logs them
# (FluidTeam::output_summary, FluidRanks::output_bytes_peak), must be at most 1.5 times its share
# of the whole fields (4 doubles a cell over n ranks: its band of planes and the exchange's rounds)
# plus two planes. Gathering the whole fields on rank 0 (two fields' worth there) fails it.
include(${CMAKE_CURRENT_LIST_DIR}/rewrite_scene.cmake)
foreach(n IN LISTS RANKS)
  execute_process(COMMAND ${PLEXUS} run ${WORK}/scene.toml --fluid-ranks ${n} --out ${WORK}/ranks${n} --overwrite
                  RESULT_VARIABLE rc OUTPUT_VARIABLE log ERROR_VARIABLE log)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "plexus run --fluid-ranks ${n} failed (${rc}):\n${log}")
  endif()
  file(STRINGS ${WORK}/ranks${n}/fluid.log lines REGEX "^fluid: output on rank ")
  list(LENGTH lines found)
  if(NOT found EQUAL n)
    message(FATAL_ERROR "${WORK}/ranks${n}/fluid.log: ${found} lines 'fluid: output on rank' for ${n} ranks")
  endif()
  foreach(line IN LISTS lines)
    if(NOT line MATCHES "^fluid: output on rank ([0-9]+) of ([0-9]+): at most ([0-9]+) bytes of field buffers; .*\\(([0-9]+) bytes a plane\\), the whole fields ([0-9]+) bytes")
      message(FATAL_ERROR "cannot read: ${line}")
    endif()
    set(rank ${CMAKE_MATCH_1})
    set(peak ${CMAKE_MATCH_3})
    set(plane ${CMAKE_MATCH_4})
    set(whole ${CMAKE_MATCH_5})
    math(EXPR bound "3 * ${whole} / (2 * ${n}) + 2 * ${plane}")
    message(STATUS "${n} ranks, rank ${rank}: ${peak} bytes of output buffers, bound ${bound} (whole fields ${whole})")
    if(peak GREATER bound)
      message(FATAL_ERROR "rank ${rank} of ${n} held ${peak} bytes of field buffers for output, more than 1.5 times "
                          "its share of the whole fields (${whole} bytes) plus two planes (${bound}):\n${line}")
    endif()
  endforeach()
endforeach()
