# Faults of coupled runs through `plexus run`: participants killed or frozen mid-run, the
# coupler frozen, an unstable flow; and CURVE between the real programs.
plexus_test(test_faults SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_faults.cpp
            LIBS plexus_coupled_test_support LABEL integration TIMEOUT 120)
add_dependencies(test_faults ${PLEXUS_COUPLED_PROGRAMS})
if(PLEXUS_MPI)  # the unstable flow on 2 fluid ranks
  target_compile_definitions(test_faults PRIVATE PLEXUS_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()

if(TARGET plexus::transport)
  plexus_test(test_faults_curve SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_faults_curve.cpp
              LIBS plexus_coupled_test_support plexus::transport LABEL integration TIMEOUT 60)
  add_dependencies(test_faults_curve plexus plexus-coupler plexus-fluid)
endif()

# The participant side of the conformance case curve-unknown-key-refused (docs/conformance.md)
# against plexus-fluid and plexus-membrane, which take --curve-key and --server-key
# (participant::add_command_line).
if(TARGET plexus-conform AND TARGET plexus-fluid)
  add_test(NAME conform_fluid_curve-unknown-key-refused
           COMMAND plexus-conform participant --program $<TARGET_FILE:plexus-fluid>
                   --scene ${PROJECT_SOURCE_DIR}/configs/channel_poiseuille.toml --case curve-unknown-key-refused)
  set_tests_properties(conform_fluid_curve-unknown-key-refused PROPERTIES LABELS integration TIMEOUT 60
                       FAIL_REGULAR_EXPRESSION "FAIL |SKIP ")
endif()
if(TARGET plexus-conform AND TARGET plexus-membrane)
  add_test(NAME conform_membrane_curve-unknown-key-refused
           COMMAND plexus-conform participant --program $<TARGET_FILE:plexus-membrane> --role membrane/0
                   --scene ${CMAKE_CURRENT_LIST_DIR}/scenes/conform_membrane.toml --case curve-unknown-key-refused)
  set_tests_properties(conform_membrane_curve-unknown-key-refused PROPERTIES LABELS integration TIMEOUT 60
                       FAIL_REGULAR_EXPRESSION "FAIL |SKIP ")
endif()
