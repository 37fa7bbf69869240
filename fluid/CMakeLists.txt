# The fluid library: every source in src/ (lattice Boltzmann, geometry, immersed boundary).
file(GLOB PLEXUS_FLUID_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(plexus_fluid ${PLEXUS_FLUID_SOURCES})
add_library(plexus::fluid ALIAS plexus_fluid)
target_include_directories(plexus_fluid PUBLIC include)
target_link_libraries(plexus_fluid PUBLIC plexus::common OpenMP::OpenMP_CXX PRIVATE PNG::PNG plexus::options)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/app/CMakeLists.txt)
  add_subdirectory(app)
endif()
