# Strangers, forged origins and bounded queues (docs/protocol.md 4.1.1, 3.5, 6): the step loop
# against the in-process transport, the launcher's choice of culprit, and coupler-side
# conformance cases of plexus-conform that only the coupler side has.
if(TARGET plexus-coupler)
  plexus_test(test_strangers SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_strangers.cpp ${PROJECT_SOURCE_DIR}/coupler/src/step_loop.cpp
              LIBS plexus::coupler_scene plexus::transport plexus::validate plexus::io LABEL unit TIMEOUT 30)
endif()

# Coupler-side conformance cases of docs/conformance.md "Strangers and limits": a stranger during a
# live run (the run message for message the undisturbed one), a forged ABORT origin, an ABORT
# without keys, CONFIG without WELCOME, oversized and flooding strangers (bounded memory).
if(TARGET plexus-conform AND TARGET plexus-coupler)
  foreach(c IN ITEMS stranger-during-live-run forged-abort-origin abort-missing-keys config-without-welcome
                     oversized-peer flooding-peer)
    add_test(NAME conform_coupler_${c} COMMAND plexus-conform coupler --program $<TARGET_FILE:plexus-coupler> --case ${c})
    set_tests_properties(conform_coupler_${c} PROPERTIES LABELS integration TIMEOUT 60 FAIL_REGULAR_EXPRESSION "FAIL ")
  endforeach()
endif()

# The launcher's supervision: culprit and log modes (coupler/launcher/process.cpp).
plexus_test(test_launcher SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_launcher.cpp ${PROJECT_SOURCE_DIR}/coupler/launcher/process.cpp
            LIBS plexus::common LABEL unit TIMEOUT 30)
target_include_directories(test_launcher PRIVATE ${PROJECT_SOURCE_DIR}/coupler/launcher)

# Strangers against `plexus run` of real programs, and the modes of the run directory.
if(TARGET plexus::transport)
  plexus_test(test_faults_guard SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_faults_guard.cpp
              LIBS plexus_coupled_test_support plexus::transport LABEL integration TIMEOUT 90)
  add_dependencies(test_faults_guard plexus plexus-coupler plexus-fluid)
endif()

# The participant library refuses a WELCOME of session 0 (docs/protocol.md 5).
if(TARGET plexus::participant)
  plexus_test(test_session_zero SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_session_zero.cpp
              LIBS plexus::participant LABEL unit TIMEOUT 30)
endif()

# compute_s counts from CONFIG (docs/protocol.md 4.2; a restart printed "computes 116 %").
if(TARGET plexus::participant)
  plexus_test(test_compute_seconds SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_compute_seconds.cpp
              LIBS plexus::participant LABEL unit TIMEOUT 30)
endif()
