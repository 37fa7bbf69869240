# SCENE rewritten by REPLACE (pairs "from=>to", comma separated) into ${WORK}/scene.toml, for the
# plexus run scripts of this folder (plexus_run.cmake, output_memory.cmake).
file(MAKE_DIRECTORY ${WORK})
file(READ ${SCENE} text)
string(REPLACE "," ";" REPLACE "${REPLACE}")
foreach(pair IN LISTS REPLACE)
  string(REPLACE "=>" ";" pair "${pair}")
  list(GET pair 0 from)
  list(GET pair 1 to)
  string(REPLACE "${from}" "${to}" text "${text}")
endforeach()
file(WRITE ${WORK}/scene.toml "${text}")
