# The step loop against fake participants (in-process transport), and the conformance cases
# of plexus-conform against plexus's own three programs (docs/conformance.md).
if(TARGET plexus-coupler)
  plexus_test(test_step_loop SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_step_loop.cpp ${PROJECT_SOURCE_DIR}/coupler/src/step_loop.cpp
              LIBS plexus::coupler_scene plexus::transport plexus::validate plexus::io LABEL unit TIMEOUT 30)
  # The coupler's entry checks of what it forwards (coupler/validate.hpp, docs/protocol.md 6.1).
  plexus_test(test_validate SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_validate.cpp ${PROJECT_SOURCE_DIR}/coupler/src/step_loop.cpp
              LIBS plexus::coupler_scene plexus::transport plexus::validate plexus::io LABEL unit TIMEOUT 30)
endif()

# Every case of plexus-conform against plexus-fluid, plexus-membrane and plexus-coupler
# (docs/conformance.md). Each case starts its own processes on an ipc:// path of its own.
if(TARGET plexus-conform AND TARGET plexus-fluid AND TARGET plexus-membrane)
  set(PLEXUS_CONFORM_CASES handshake-ok version-major-refused version-minor-accepted wrong-session unknown-type
      truncated-frame oversized-frame out-of-order-sequence peer-killed peer-frozen peer-never-connects
      abort-propagation clean-bye streamed-steps exchange-interval)
  foreach(c IN LISTS PLEXUS_CONFORM_CASES)
    add_test(NAME conform_fluid_${c}
             COMMAND plexus-conform participant --program $<TARGET_FILE:plexus-fluid>
                     --scene ${PROJECT_SOURCE_DIR}/configs/channel_poiseuille.toml --case ${c})
    add_test(NAME conform_membrane_${c}
             COMMAND plexus-conform participant --program $<TARGET_FILE:plexus-membrane> --role membrane/0
                     --scene ${CMAKE_CURRENT_LIST_DIR}/scenes/conform_membrane.toml --case ${c})
    add_test(NAME conform_coupler_${c} COMMAND plexus-conform coupler --program $<TARGET_FILE:plexus-coupler> --case ${c})
    set_tests_properties(conform_fluid_${c} conform_membrane_${c} conform_coupler_${c}
                         PROPERTIES LABELS integration TIMEOUT 60 FAIL_REGULAR_EXPRESSION "FAIL ")
  endforeach()
  add_test(NAME conform_coupler_curve-unknown-key-refused
           COMMAND plexus-conform coupler --program $<TARGET_FILE:plexus-coupler> --case curve-unknown-key-refused)
  set_tests_properties(conform_coupler_curve-unknown-key-refused PROPERTIES LABELS integration TIMEOUT 60)
  # A restart from a checkpoint whose participant file was changed is refused before any WELCOME.
  add_test(NAME conform_coupler_tampered-checkpoint
           COMMAND plexus-conform coupler --program $<TARGET_FILE:plexus-coupler> --case tampered-checkpoint)
  set_tests_properties(conform_coupler_tampered-checkpoint PROPERTIES LABELS integration TIMEOUT 60
                       FAIL_REGULAR_EXPRESSION "FAIL ")
  # Protocol 1.2 against a participant of 1.1 (docs/protocol.md 7): coupler side only.
  add_test(NAME conform_coupler_minor-1.1-peer
           COMMAND plexus-conform coupler --program $<TARGET_FILE:plexus-coupler> --case minor-1.1-peer)
  set_tests_properties(conform_coupler_minor-1.1-peer PROPERTIES LABELS integration TIMEOUT 60
                       FAIL_REGULAR_EXPRESSION "FAIL ")
endif()

# Issue 12, participant side only (docs/conformance.md): names and numbers are checked where they
# enter plexus-fluid and plexus-membrane; a refusal is an ERROR naming the field and index.
if(TARGET plexus-conform AND TARGET plexus-fluid AND TARGET plexus-membrane)
  set(PLEXUS_CONFORM_ENTRY_CASES traversal-names unknown-section session-zero non-finite-data short-node-array
      long-node-array)
  foreach(c IN LISTS PLEXUS_CONFORM_ENTRY_CASES)
    add_test(NAME conform_fluid_${c}
             COMMAND plexus-conform participant --program $<TARGET_FILE:plexus-fluid>
                     --scene ${PROJECT_SOURCE_DIR}/configs/channel_poiseuille.toml --case ${c})
    add_test(NAME conform_membrane_${c}
             COMMAND plexus-conform participant --program $<TARGET_FILE:plexus-membrane> --role membrane/0
                     --scene ${CMAKE_CURRENT_LIST_DIR}/scenes/conform_membrane.toml --case ${c})
    set_tests_properties(conform_fluid_${c} conform_membrane_${c}
                         PROPERTIES LABELS integration TIMEOUT 60 FAIL_REGULAR_EXPRESSION "FAIL ")
  endforeach()
endif()

# Protocol 1.2: a malformed or foreign reference mesh is refused by plexus-membrane, which adopts
# the meshes (docs/protocol.md 4.1.2); not registered for participants that ignore them.
if(TARGET plexus-conform AND TARGET plexus-membrane)
  add_test(NAME conform_membrane_bad-reference-mesh
           COMMAND plexus-conform participant --program $<TARGET_FILE:plexus-membrane> --role membrane/0
                   --scene ${CMAKE_CURRENT_LIST_DIR}/scenes/conform_membrane.toml --case bad-reference-mesh)
  set_tests_properties(conform_membrane_bad-reference-mesh PROPERTIES LABELS integration TIMEOUT 60
                       FAIL_REGULAR_EXPRESSION "FAIL ")
endif()
