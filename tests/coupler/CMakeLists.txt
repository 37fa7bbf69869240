# Each piece of work registers its tests in its own .cmake file here.
file(GLOB PLEXUS_TEST_PARTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(part IN LISTS PLEXUS_TEST_PARTS)
  include(${part})
endforeach()
