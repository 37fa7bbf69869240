# One restart case of tests/fluid/mpi.cmake: fluid-ranks-check restarted from a checkpoint against
# the uninterrupted single-process run, byte for byte, with --storage on every multi-rank run (each
# rank's largest population array, start-up and restart included, within its share and ghost layer).
# The single-process run writes one process's fluid.h5 after AT steps (the file a spin-up or a
# one-process checkpoint leaves: every rank reads its own bricks of it, piece by piece); a run on
# WRITE_RANKS ranks (WRITE_EXTRA: its extra arguments) writes a checkpoint of rank files. Each is
# restarted on every count of RANKS.
# Mutation run (docs/fluid.md): make_solver ignoring Storage::deferred (the whole storage built,
# then distributed: the start-up before) -> every --storage run fails, the fields still agree.
string(REPLACE "," ";" EXTRA "${EXTRA}")
string(REPLACE "," ";" WRITE_EXTRA "${WRITE_EXTRA}")
string(REPLACE "," ";" RANKS "${RANKS}")
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
function(check_run name)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${name} failed (${rc}):\n${out}")
  endif()
  if(NOT name STREQUAL "serial")
    execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files ${WORK}/serial.bin ${WORK}/${name}.bin RESULT_VARIABLE differ)
    if(NOT differ EQUAL 0)
      message(FATAL_ERROR "${name}: the fields differ from the uninterrupted single-process run (${WORK}/${name}.bin)")
    endif()
  endif()
  message(STATUS "${name}: bit-identical to the uninterrupted single-process run")
endfunction()
set(mpi ${MPIEXEC} --oversubscribe --allow-run-as-root)
check_run(serial ${CHECK} ${GEOMETRY} --steps ${STEPS} --serial --checkpoint ${WORK}/whole --at ${AT}
          --out ${WORK}/serial.bin ${EXTRA})
check_run(written ${mpi} -np ${WRITE_RANKS} ${CHECK} ${GEOMETRY} --steps ${STEPS} --checkpoint ${WORK}/ranks --at ${AT}
          --storage --out ${WORK}/written.bin ${EXTRA} ${WRITE_EXTRA})
foreach(n IN LISTS RANKS)
  check_run(from_ranks_on_${n} ${mpi} -np ${n} ${CHECK} ${GEOMETRY} --steps ${STEPS} --restart ${WORK}/ranks --storage
            --out ${WORK}/from_ranks_on_${n}.bin ${EXTRA})
  check_run(from_whole_on_${n} ${mpi} -np ${n} ${CHECK} ${GEOMETRY} --steps ${STEPS} --restart ${WORK}/whole --storage
            --out ${WORK}/from_whole_on_${n}.bin ${EXTRA})
endforeach()
