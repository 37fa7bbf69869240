# The coupler's scene sections (no physics: the coupler knows only the protocol).
add_library(plexus_coupler_scene src/scene.cpp)
add_library(plexus::coupler_scene ALIAS plexus_coupler_scene)
target_include_directories(plexus_coupler_scene PUBLIC include)
target_link_libraries(plexus_coupler_scene PUBLIC plexus::common PRIVATE plexus::options)

# Programs go to <build>/bin.
set(PLEXUS_BIN_DIR ${PROJECT_BINARY_DIR}/bin CACHE INTERNAL "")

# The launcher: `plexus check` validates every section of a scene, so it links the scene readers
# of both participants; `plexus run` only starts processes.
# The seed's tables from a run directory (plexus table, plexus compare), a library for its tests.
add_library(plexus_report STATIC launcher/report.cpp)
add_library(plexus::report ALIAS plexus_report)
target_include_directories(plexus_report PUBLIC launcher)
target_link_libraries(plexus_report PUBLIC plexus::fluid PRIVATE plexus::coupler_scene plexus::io plexus::options)

add_executable(plexus launcher/main.cpp launcher/process.cpp)
target_link_libraries(plexus PRIVATE plexus::report plexus::coupler_scene plexus::fluid plexus::membrane plexus::io CLI11::CLI11 plexus::options)
set_target_properties(plexus PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PLEXUS_BIN_DIR})

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/coupler_main.cpp AND TARGET plexus::transport)
  add_executable(plexus-coupler src/coupler_main.cpp src/step_loop.cpp)
  target_link_libraries(plexus-coupler PRIVATE plexus::coupler_scene plexus::transport plexus::validate plexus::io CLI11::CLI11 plexus::options)
  set_target_properties(plexus-coupler PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PLEXUS_BIN_DIR})
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/conform/CMakeLists.txt AND TARGET plexus::transport)
  add_subdirectory(conform)
endif()
