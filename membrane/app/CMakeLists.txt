add_executable(plexus-membrane main.cpp)
target_link_libraries(plexus-membrane PRIVATE plexus::membrane plexus::participant plexus::io CLI11::CLI11 plexus::options)
set_target_properties(plexus-membrane PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
