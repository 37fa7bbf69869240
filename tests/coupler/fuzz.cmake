# Issue 12, the message fuzzer (docs/conformance.md, "Fuzzing"): fixed seeds (PLEXUS_FUZZ_SEED and
# PLEXUS_FUZZ_CASES override) against plexus-coupler, plexus-fluid and plexus-membrane, idle and during a
# live run, and another uid against a run. The generator is fuzz_messages.{hpp,cpp}; fuzz_support.{hpp,cpp}
# sends, injects strangers and compares runs bit for bit.

# What the fuzzer found, pinned down at the codec and the transport: quadratic map decoding, wire bytes
# quoted raw in refusals, a stranger's sequence numbers left to a routing id.
if(TARGET plexus::transport)
  plexus_test(test_fuzz_regressions SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_fuzz_regressions.cpp LIBS plexus::transport
              LABEL unit TIMEOUT 60)
endif()

if(TARGET plexus-coupler AND TARGET plexus-fluid AND TARGET plexus-membrane AND TARGET plexus)
  add_library(plexus_fuzz_support STATIC ${CMAKE_CURRENT_LIST_DIR}/fuzz_messages.cpp
                                         ${CMAKE_CURRENT_LIST_DIR}/fuzz_support.cpp
                                         ${PROJECT_SOURCE_DIR}/coupler/conform/wire.cpp)
  target_include_directories(plexus_fuzz_support PUBLIC ${CMAKE_CURRENT_LIST_DIR} ${PROJECT_SOURCE_DIR}/coupler/conform)
  target_link_libraries(plexus_fuzz_support PUBLIC plexus::coupler_scene plexus::transport plexus_coupled_test_support
                                            PRIVATE plexus::options)
  target_compile_definitions(plexus_fuzz_support PRIVATE PLEXUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

  plexus_test(test_fuzz SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_fuzz.cpp LIBS plexus_fuzz_support
              LABEL integration TIMEOUT 240)
  add_dependencies(test_fuzz plexus plexus-coupler plexus-fluid plexus-membrane)

  # Another uid (nobody) against a live run, over ipc and tcp; skips (with the reason) unless run as root.
  plexus_test(test_other_uid SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_other_uid.cpp LIBS plexus_fuzz_support
              LABEL integration TIMEOUT 240)
  add_dependencies(test_other_uid plexus plexus-coupler plexus-fluid plexus-membrane)
endif()
