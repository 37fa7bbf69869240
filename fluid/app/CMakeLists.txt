add_executable(plexus-fluid main.cpp)
target_link_libraries(plexus-fluid PRIVATE plexus::fluid plexus::participant plexus::io CLI11::CLI11 plexus::options)
set_target_properties(plexus-fluid PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
