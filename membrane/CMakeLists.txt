# The membrane library: every source in src/ (meshes, generators, measures, forces).
file(GLOB PLEXUS_MEMBRANE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(plexus_membrane ${PLEXUS_MEMBRANE_SOURCES})
add_library(plexus::membrane ALIAS plexus_membrane)
target_include_directories(plexus_membrane PUBLIC include)
target_link_libraries(plexus_membrane PUBLIC plexus::common Eigen3::Eigen PRIVATE plexus::options)
# sqrt without the errno branch in the force loops (no caller reads errno).
target_compile_options(plexus_membrane PRIVATE -fno-math-errno)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/app/CMakeLists.txt)
  add_subdirectory(app)
endif()
