# The participant side of the protocol (handshake, requests, faults), for plexus-fluid,
# plexus-membrane and any solver written in C++.
add_library(plexus_participant src/participant.cpp src/command_line.cpp)
add_library(plexus::participant ALIAS plexus_participant)
target_include_directories(plexus_participant PUBLIC include)
target_link_libraries(plexus_participant PUBLIC plexus::transport PRIVATE plexus::io_files CLI11::CLI11 plexus::options)
target_compile_definitions(plexus_participant PRIVATE PLEXUS_VERSION="${PROJECT_VERSION}")

# Entry checks of the numbers and names the protocol carries (docs/protocol.md 6.1), shared by the
# coupler (which forwards data) and every C++ participant (coupler/src/validate.cpp).
add_library(plexus_validate STATIC ${CMAKE_CURRENT_SOURCE_DIR}/../src/validate.cpp)
add_library(plexus::validate ALIAS plexus_validate)
target_include_directories(plexus_validate PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/../include)
target_link_libraries(plexus_validate PUBLIC plexus::transport plexus::common PRIVATE plexus::io_files plexus::options)
target_link_libraries(plexus_participant PUBLIC plexus::validate)
