# One case of tests/fluid/mpi.cmake: fluid-ranks-check --serial, then under mpirun on each count
# of RANKS; every file must equal the serial one byte for byte.
# Mutations that make it fail (tried, docs/fluid.md): skip the halo exchange of odd steps
# (MpiHaloExchange::exchange returns for phase >= 3) -> 2 ranks differ; let the periodic links
# run on every rank -> no difference (they copy the same values), so that one is not a mutation.
string(REPLACE "," ";" EXTRA "${EXTRA}")  # the arguments, comma separated in mpi.cmake
file(MAKE_DIRECTORY ${WORK})
execute_process(COMMAND ${CHECK} ${GEOMETRY} --steps ${STEPS} --out ${WORK}/serial.bin --serial ${EXTRA}
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the single-process run failed (${rc})")
endif()
foreach(n IN LISTS RANKS)
  execute_process(COMMAND ${MPIEXEC} --oversubscribe --allow-run-as-root -np ${n} ${CHECK} ${GEOMETRY}
                          --steps ${STEPS} --out ${WORK}/ranks${n}.bin ${EXTRA}
                  RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "the run on ${n} ranks failed (${rc})")
  endif()
  execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files ${WORK}/serial.bin ${WORK}/ranks${n}.bin
                  RESULT_VARIABLE differ)
  if(NOT differ EQUAL 0)
    message(FATAL_ERROR "${n} ranks: the fields differ from the single-process run (${WORK}/ranks${n}.bin)")
  endif()
  message(STATUS "${n} ranks: bit-identical to the single-process run")
endforeach()
