# Issue 12, the message fuzzer (docs/conformance.md, "Fuzzing").
# What the fuzzer found, pinned down at the codec: quadratic map decoding, wire bytes quoted raw in refusals.
if(TARGET plexus::protocol)
  plexus_test(test_fuzz_regressions SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_fuzz_regressions.cpp LIBS plexus::protocol
              LABEL unit TIMEOUT 60)
endif()
