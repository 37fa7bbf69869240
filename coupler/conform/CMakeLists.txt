# plexus-conform: the conformance tool of the coupling protocol (docs/conformance.md).
add_executable(plexus-conform main.cpp wire.cpp participant_cases.cpp coupler_cases.cpp)
target_link_libraries(plexus-conform PRIVATE plexus::coupler_scene plexus::transport CLI11::CLI11 plexus::options)
set_target_properties(plexus-conform PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PLEXUS_BIN_DIR})
