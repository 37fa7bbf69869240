# plexus run with the fluid on several ranks against the fluid on one (tests/fluid/mpi.cmake):
# SCENE rewritten to a short run (REPLACE: pairs "from=>to", comma separated), run once with one
# fluid rank, then with --fluid-ranks n for each n of RANKS; every field file and CSV must be
# equal. RESTART_RANKS: also resume the last multi-rank run from its first checkpoint on each of
# these rank counts (the last outputs removed first) and compare again. SPIN_UP: every run starts
# from one developed flow (plexus spin-up first, then --spin-up: each fluid rank reads its own
# bricks of spin_up.h5).
# Mutation that makes it fail (tried): rank 0 skips the gather of the stencil cells after a step
# (FluidTeam::step_here) -> the capsule's velocities, so cell_0.csv and the cell files, differ.
include(${CMAKE_CURRENT_LIST_DIR}/rewrite_scene.cmake)
get_filename_component(scene_dir ${SCENE} DIRECTORY)
set(spin_up_args "")
if(SPIN_UP)
  execute_process(COMMAND ${PLEXUS} spin-up ${WORK}/scene.toml --out ${WORK}/spun RESULT_VARIABLE rc
                  OUTPUT_VARIABLE log ERROR_VARIABLE log)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "plexus spin-up failed (${rc}):\n${log}")
  endif()
  set(spin_up_args --spin-up ${WORK}/spun/spin_up.h5)
endif()
function(plexus_run out)
  execute_process(COMMAND ${PLEXUS} run ${ARGN} ${spin_up_args} --out ${WORK}/${out} --overwrite RESULT_VARIABLE rc
                  OUTPUT_VARIABLE log ERROR_VARIABLE log)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "plexus run ${ARGN} failed (${rc}):\n${log}")
  endif()
  if(SPIN_UP)
    file(READ ${WORK}/${out}/fluid.log fluid_log)
    if(NOT fluid_log MATCHES "developed flow from spin_up.h5")
      message(FATAL_ERROR "plexus run ${ARGN} did not start from spin_up.h5:\n${fluid_log}")
    endif()
  endif()
endfunction()
function(same reference other)
  execute_process(COMMAND ${PYTHON} ${CMAKE_CURRENT_LIST_DIR}/same_outputs.py ${WORK}/${reference} ${WORK}/${other}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE said ERROR_VARIABLE said)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${other} differs from ${reference}: ${said}")
  endif()
  message(STATUS "${said}")
endfunction()
plexus_run(ranks1 ${WORK}/scene.toml)
foreach(n IN LISTS RANKS)
  plexus_run(ranks${n} ${WORK}/scene.toml --fluid-ranks ${n})
  same(ranks1 ranks${n})
  set(last ranks${n})
  set(last_ranks ${n})
endforeach()
foreach(n IN LISTS RESTART_RANKS)
  file(REMOVE_RECURSE ${WORK}/restart${n})
  file(COPY ${WORK}/${last}/ DESTINATION ${WORK}/restart${n})
  file(GLOB checkpoints ${WORK}/restart${n}/checkpoints/step_*)
  list(SORT checkpoints)
  list(GET checkpoints 0 first)
  file(GLOB later ${WORK}/restart${n}/checkpoints/step_*)
  list(REMOVE_ITEM later ${first})
  if(later)  # resume from the first checkpoint, not the latest
    file(REMOVE_RECURSE ${later})
    get_filename_component(first_name ${first} NAME)
    file(WRITE ${WORK}/restart${n}/checkpoints/latest "${first_name}\n")
  endif()
  # A checkpoint of n fluid ranks: one file a rank, each in the manifest (FluidTeam::checkpoint).
  # Mutation run: the followers not writing their file -> the coupler refuses CHECKPOINT_DONE.
  math(EXPR top "${last_ranks} - 1")
  file(READ ${first}/manifest.txt manifest)
  foreach(r RANGE ${top})
    if(NOT EXISTS ${first}/fluid_r${r}.h5 OR NOT manifest MATCHES "file fluid fluid_r${r}\\.h5 [0-9a-f]+")
      message(FATAL_ERROR "${first}: no fluid_r${r}.h5 of ${last_ranks} fluid ranks, or not in manifest.txt:\n${manifest}")
    endif()
  endforeach()
  # The last output goes: the resumed run must write it again.
  file(GLOB outputs ${WORK}/restart${n}/fluid_*.h5)
  list(SORT outputs)
  list(GET outputs -1 newest)
  string(REGEX REPLACE ".*fluid_([0-9]+)\\.h5$" "\\1" newest_step ${newest})
  file(REMOVE ${WORK}/restart${n}/fluid_${newest_step}.h5 ${WORK}/restart${n}/cells_${newest_step}.h5)
  execute_process(COMMAND ${PLEXUS} run --restart ${WORK}/restart${n} --fluid-ranks ${n} RESULT_VARIABLE rc
                  OUTPUT_VARIABLE log ERROR_VARIABLE log)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "plexus run --restart on ${n} fluid ranks failed (${rc}):\n${log}")
  endif()
  same(ranks1 restart${n})
endforeach()
