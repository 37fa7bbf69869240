# The participant side of the protocol (handshake, requests, faults), for plexus-fluid,
# plexus-membrane and any solver written in C++.
add_library(plexus_participant src/participant.cpp src/command_line.cpp)
add_library(plexus::participant ALIAS plexus_participant)
target_include_directories(plexus_participant PUBLIC include)
target_link_libraries(plexus_participant PUBLIC plexus::transport PRIVATE CLI11::CLI11 plexus::options)
target_compile_definitions(plexus_participant PRIVATE PLEXUS_VERSION="${PROJECT_VERSION}")
