# ZeroMQ ROUTER/DEALER endpoints and the in-process fake, behind one Endpoint interface.
add_library(plexus_transport src/endpoint.cpp src/curve.cpp src/zmq_endpoint.cpp src/fake.cpp)
add_library(plexus::transport ALIAS plexus_transport)
target_include_directories(plexus_transport PUBLIC include)
target_link_libraries(plexus_transport PUBLIC plexus::protocol cppzmq PRIVATE plexus::options)
