# The fluid on several MPI ranks (fluid/mpi, docs/fluid.md): 1 to 4 ranks against one process,
# bit for bit. Only with PLEXUS_MPI; oversubscribed (this machine has 2 cores), one thread a rank.
if(PLEXUS_MPI)
  add_executable(fluid-ranks-check ${CMAKE_CURRENT_LIST_DIR}/ranks/fluid_ranks_check.cpp)
  target_link_libraries(fluid-ranks-check PRIVATE plexus::fluid_mpi plexus::fluid_start plexus::io_mpi plexus::common CLI11::CLI11 plexus::options)
  # name | geometry | steps | extra arguments (comma separated). plexus_mask: a mask scene with inlet
  # and outlet (the synthetic plexus at 2 um); mutation run: the odd steps' sweep exchange skipped
  # fails it on 2 ranks. *_overlap: the same with the sweep overlapped with the exchange
  # (plexus-fluid --overlap); mutation run: the last boundary brick swept after start() fails them.
  set(PLEXUS_RANKS_CASES
      "dense|dense|21|"
      "dense19|dense19|21|"
      "slab|slab|21|"
      "channel|${PROJECT_SOURCE_DIR}/configs/channel_poiseuille.toml|21|"
      "pillars|${PROJECT_SOURCE_DIR}/configs/pillars_channel.toml|15|--dx=2 um"
      "channel_dealt|${PROJECT_SOURCE_DIR}/configs/channel_poiseuille.toml|21|--round-robin"
      "pillars_dealt|${PROJECT_SOURCE_DIR}/configs/pillars_channel.toml|15|--dx=2 um,--round-robin"
      "plexus_mask|${PROJECT_SOURCE_DIR}/configs/plexus_synthetic.toml|15|--dx=2 um"
      "capsule|dense|20|--capsule"
      "dense_overlap|dense|21|--overlap"
      "pillars_overlap|${PROJECT_SOURCE_DIR}/configs/pillars_channel.toml|15|--dx=2 um,--overlap"
      "plexus_mask_overlap|${PROJECT_SOURCE_DIR}/configs/plexus_synthetic.toml|15|--dx=2 um,--overlap"
      "capsule_overlap|dense|20|--capsule,--overlap"
      "capsule_channel|${PROJECT_SOURCE_DIR}/configs/channel_poiseuille.toml|20|--capsule")
  foreach(entry IN LISTS PLEXUS_RANKS_CASES)
    string(REPLACE "|" ";" parts "${entry}")
    list(GET parts 0 name)
    list(GET parts 1 geometry)
    list(GET parts 2 steps)
    list(LENGTH parts n)
    set(extra "")
    if(n GREATER 3)
      list(GET parts 3 extra)
    endif()
    add_test(NAME fluid_ranks_${name}
             COMMAND ${CMAKE_COMMAND} -DCHECK=$<TARGET_FILE:fluid-ranks-check> -DMPIEXEC=${MPIEXEC_EXECUTABLE}
                     -DGEOMETRY=${geometry} -DSTEPS=${steps} "-DEXTRA=${extra}" -DRANKS=1\;2\;3\;4
                     -DWORK=${CMAKE_CURRENT_BINARY_DIR}/fluid_ranks_${name}
                     -P ${CMAKE_CURRENT_LIST_DIR}/ranks/compare.cmake)
    set_tests_properties(fluid_ranks_${name} PROPERTIES LABELS integration TIMEOUT 300
                         ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1;OMP_WAIT_POLICY=PASSIVE")
  endforeach()
  # The tall box on 2 ranks, whose held arrays are padded on to one process's stride modulo 2 MiB
  # (LbmSolver::held_stride; the boxes above are too small for that). Mutation run: the output's
  # reads (read_at) with the least stride, lanes x held bricks + 16, fail it; every case above passes.
  add_test(NAME fluid_ranks_tall
           COMMAND ${CMAKE_COMMAND} -DCHECK=$<TARGET_FILE:fluid-ranks-check> -DMPIEXEC=${MPIEXEC_EXECUTABLE}
                   -DGEOMETRY=tall -DSTEPS=9 -DEXTRA= -DRANKS=2 -DWORK=${CMAKE_CURRENT_BINARY_DIR}/fluid_ranks_tall
                   -P ${CMAKE_CURRENT_LIST_DIR}/ranks/compare.cmake)
  set_tests_properties(fluid_ranks_tall PROPERTIES LABELS integration TIMEOUT 300
                       ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1;OMP_WAIT_POLICY=PASSIVE")
endif()

# The populations each rank holds: at most its share of one process's plus its ghost layer as the
# partition reports it, and its force field at most 25 B a held slot (fluid-ranks-check --storage;
# the mutation runs are named there).
if(PLEXUS_MPI)
  foreach(entry IN ITEMS "channel|${PROJECT_SOURCE_DIR}/configs/channel_poiseuille.toml|"
                         "pillars|${PROJECT_SOURCE_DIR}/configs/pillars_channel.toml|--dx=2 um"
                         "tall|tall|")
    string(REPLACE "|" ";" parts "${entry}")
    list(GET parts 0 name)
    list(GET parts 1 geometry)
    list(GET parts 2 extra)
    foreach(n 2 4)
      add_test(NAME fluid_ranks_storage_${name}_${n}
               COMMAND ${MPIEXEC_EXECUTABLE} --oversubscribe --allow-run-as-root -np ${n}
                       $<TARGET_FILE:fluid-ranks-check> ${geometry} --steps 2 --storage ${extra}
                       --out ${CMAKE_CURRENT_BINARY_DIR}/fluid_ranks_storage_${name}_${n}.bin)
      set_tests_properties(fluid_ranks_storage_${name}_${n} PROPERTIES LABELS integration TIMEOUT 120
                           ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1;OMP_WAIT_POLICY=PASSIVE")
    endforeach()
  endforeach()
endif()

# Restarts (fluid-ranks-check --checkpoint, --restart) against the uninterrupted run, bit for bit,
# and each rank's largest population array within its share and ghost layer (restart.cmake):
# channel_poiseuille from 2 rank files on 1, 2 and 3 ranks (the same count reads its own file), and
# the pillar channel from 3 rank files of bricks dealt round robin on 3 ranks (files of another
# decomposition: every rank reads every file) and 2; each also from one process's fluid.h5.
if(PLEXUS_MPI)
  foreach(entry IN ITEMS "channel|${PROJECT_SOURCE_DIR}/configs/channel_poiseuille.toml|21|9||2|1,2,3"
                         "pillars|${PROJECT_SOURCE_DIR}/configs/pillars_channel.toml|15|8|--dx=2 um|3|3,2")
    string(REPLACE "|" ";" parts "${entry}")
    list(GET parts 0 name)
    list(GET parts 1 geometry)
    list(GET parts 2 steps)
    list(GET parts 3 at)
    list(GET parts 4 extra)
    list(GET parts 5 write_ranks)
    list(GET parts 6 restart_ranks)
    set(write_extra "")
    if(name STREQUAL "pillars")
      set(write_extra "--round-robin")
    endif()
    add_test(NAME fluid_ranks_restart_${name}
             COMMAND ${CMAKE_COMMAND} -DCHECK=$<TARGET_FILE:fluid-ranks-check> -DMPIEXEC=${MPIEXEC_EXECUTABLE}
                     -DGEOMETRY=${geometry} -DSTEPS=${steps} -DAT=${at} "-DEXTRA=${extra}" -DWRITE_RANKS=${write_ranks}
                     "-DWRITE_EXTRA=${write_extra}" -DRANKS=${restart_ranks}
                     -DWORK=${CMAKE_CURRENT_BINARY_DIR}/fluid_ranks_restart_${name}
                     -P ${CMAKE_CURRENT_LIST_DIR}/ranks/restart.cmake)
    set_tests_properties(fluid_ranks_restart_${name} PROPERTIES LABELS integration TIMEOUT 300
                         ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1;OMP_WAIT_POLICY=PASSIVE")
  endforeach()
endif()

# plexus run with --fluid-ranks against one fluid rank: the whole coupled run (fields, cell files,
# CSV), and a restart from a 2-rank checkpoint on 2 and on 1 rank.
if(PLEXUS_MPI AND "coupler" IN_LIST PLEXUS_COMPONENTS AND "membrane" IN_LIST PLEXUS_COMPONENTS)
  set(PLEXUS_RANKS_ENV "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1;OMP_WAIT_POLICY=PASSIVE")
  add_test(NAME fluid_ranks_plexus_run_capsule
           COMMAND ${CMAKE_COMMAND} -DPLEXUS=$<TARGET_FILE:plexus> -DPYTHON=/usr/bin/python3
                   -DSCENE=${PROJECT_SOURCE_DIR}/configs/capsule_shear.toml
                   "-DREPLACE=steps = 1200=>steps = 200,every = 600=>every = 100"
                   -DRANKS=3\;4\;2 -DRESTART_RANKS=2\;1 -DWORK=${CMAKE_CURRENT_BINARY_DIR}/fluid_ranks_plexus_run_capsule
                   -P ${CMAKE_CURRENT_LIST_DIR}/ranks/plexus_run.cmake)
  add_test(NAME fluid_ranks_plexus_run_channel
           COMMAND ${CMAKE_COMMAND} -DPLEXUS=$<TARGET_FILE:plexus> -DPYTHON=/usr/bin/python3
                   -DSCENE=${PROJECT_SOURCE_DIR}/configs/channel_poiseuille.toml
                   "-DREPLACE=duration = \"2 ms\"=>duration = \"0.2 ms\",interval = \"0.5 ms\"=>interval = \"0.1 ms\""
                   -DRANKS=2\;3 -DWORK=${CMAKE_CURRENT_BINARY_DIR}/fluid_ranks_plexus_run_channel
                   -P ${CMAKE_CURRENT_LIST_DIR}/ranks/plexus_run.cmake)
  # The same from a developed flow (plexus spin-up): every fluid rank reads its bricks of spin_up.h5.
  # Mutation run: the ranks of several not loading spin_up.h5 (load_start) -> the fields differ.
  add_test(NAME fluid_ranks_plexus_run_spin_up
           COMMAND ${CMAKE_COMMAND} -DPLEXUS=$<TARGET_FILE:plexus> -DPYTHON=/usr/bin/python3
                   -DSCENE=${PROJECT_SOURCE_DIR}/configs/channel_poiseuille.toml
                   "-DREPLACE=duration = \"2 ms\"=>duration = \"0.2 ms\",interval = \"0.5 ms\"=>interval = \"0.1 ms\""
                   -DRANKS=2\;3 -DSPIN_UP=ON -DWORK=${CMAKE_CURRENT_BINARY_DIR}/fluid_ranks_plexus_run_spin_up
                   -P ${CMAKE_CURRENT_LIST_DIR}/ranks/plexus_run.cmake)
  # Solid cells (the pillars) in the bands of the output, and the solid field written by bands.
  add_test(NAME fluid_ranks_plexus_run_pillars
           COMMAND ${CMAKE_COMMAND} -DPLEXUS=$<TARGET_FILE:plexus> -DPYTHON=/usr/bin/python3
                   -DSCENE=${PROJECT_SOURCE_DIR}/configs/pillars_channel.toml
                   "-DREPLACE=duration = \"10 ms\"=>duration = \"0.1 ms\",interval = \"2 ms\"=>interval = \"0.05 ms\""
                   -DRANKS=2\;3 -DWORK=${CMAKE_CURRENT_BINARY_DIR}/fluid_ranks_plexus_run_pillars
                   -P ${CMAKE_CURRENT_LIST_DIR}/ranks/plexus_run.cmake)
  # A channel 3 planes thick on 4 ranks: rank 3 has no band of planes and writes an empty
  # selection of every dataset in the collective HDF5 write (FluidRanks::band_planes).
  add_test(NAME fluid_ranks_plexus_run_thin
           COMMAND ${CMAKE_COMMAND} -DPLEXUS=$<TARGET_FILE:plexus> -DPYTHON=/usr/bin/python3
                   -DSCENE=${PROJECT_SOURCE_DIR}/configs/channel_poiseuille.toml
                   "-DREPLACE=duration = \"2 ms\"=>duration = \"0.2 ms\",interval = \"0.5 ms\"=>interval = \"0.1 ms\",\"20 um\"=>\"3 um\""
                   -DRANKS=4\;3 -DWORK=${CMAKE_CURRENT_BINARY_DIR}/fluid_ranks_plexus_run_thin
                   -P ${CMAKE_CURRENT_LIST_DIR}/ranks/plexus_run.cmake)
  set_tests_properties(fluid_ranks_plexus_run_capsule fluid_ranks_plexus_run_channel fluid_ranks_plexus_run_spin_up fluid_ranks_plexus_run_pillars fluid_ranks_plexus_run_thin PROPERTIES
                       LABELS integration TIMEOUT 300 ENVIRONMENT "${PLEXUS_RANKS_ENV}")
endif()

# The output on several ranks holds no whole field on any rank (docs/fluid.md, "Output on several
# ranks"): each rank's largest output buffers at most 1.5 times its share plus two planes.
# Mutation run: FluidRanks::band_planes() giving rank 0 every plane (the whole fields brought to
# rank 0 and written from there, as when they were gathered) fails it (rank 0 of 2: 512000 bytes
# against a bound of 327680), while fluid_ranks_channel and fluid_ranks_plexus_run_channel pass.
if(PLEXUS_MPI AND "coupler" IN_LIST PLEXUS_COMPONENTS)
  add_test(NAME fluid_ranks_output_memory
           COMMAND ${CMAKE_COMMAND} -DPLEXUS=$<TARGET_FILE:plexus>
                   -DSCENE=${PROJECT_SOURCE_DIR}/configs/channel_poiseuille.toml
                   "-DREPLACE=duration = \"2 ms\"=>duration = \"0.2 ms\",interval = \"0.5 ms\"=>interval = \"0.1 ms\",\"20 um\"=>\"40 um\""
                   -DRANKS=2\;3 -DWORK=${CMAKE_CURRENT_BINARY_DIR}/fluid_ranks_output_memory
                   -P ${CMAKE_CURRENT_LIST_DIR}/ranks/output_memory.cmake)
  set_tests_properties(fluid_ranks_output_memory PROPERTIES LABELS integration TIMEOUT 300
                       ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1;OMP_WAIT_POLICY=PASSIVE")
endif()

# A fluid rank killed mid-run: every process gone within 10 s, naming the rank and the step.
if(PLEXUS_MPI AND "coupler" IN_LIST PLEXUS_COMPONENTS AND "membrane" IN_LIST PLEXUS_COMPONENTS)
  add_test(NAME fluid_ranks_killed
           COMMAND ${CMAKE_CURRENT_LIST_DIR}/ranks/kill_rank.sh $<TARGET_FILE:plexus>
                   ${PROJECT_SOURCE_DIR}/configs/capsule_shear.toml ${CMAKE_CURRENT_BINARY_DIR}/fluid_ranks_killed)
  add_test(NAME fluid_ranks_killed_root
           COMMAND ${CMAKE_CURRENT_LIST_DIR}/ranks/kill_rank.sh $<TARGET_FILE:plexus>
                   ${PROJECT_SOURCE_DIR}/configs/capsule_shear.toml ${CMAKE_CURRENT_BINARY_DIR}/fluid_ranks_killed_root)
  set_tests_properties(fluid_ranks_killed PROPERTIES LABELS integration TIMEOUT 120 ENVIRONMENT "${PLEXUS_RANKS_ENV}")
  set_tests_properties(fluid_ranks_killed_root PROPERTIES LABELS integration TIMEOUT 120
                       ENVIRONMENT "${PLEXUS_RANKS_ENV};KILL_RANK=0")
endif()
