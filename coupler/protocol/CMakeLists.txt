# The wire format of docs/protocol.md: no ZeroMQ here, so any transport (or a test) can use it.
add_library(plexus_protocol src/message.cpp src/codec.cpp src/messages.cpp)
add_library(plexus::protocol ALIAS plexus_protocol)
target_include_directories(plexus_protocol PUBLIC include)
target_link_libraries(plexus_protocol PUBLIC plexus::common PRIVATE plexus::options)

# plexus-golden <dir>: writes the golden byte file of every message type (tests/protocol/golden).
add_executable(plexus-golden tools/plexus_golden.cpp)
target_link_libraries(plexus-golden PRIVATE plexus::protocol plexus::options)
