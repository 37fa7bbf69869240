# The output and checkpoint library: HDF5 snapshots with XDMF indices, CSV time series,
# checkpoints. It takes plain arrays, so the fluid and membrane processes both use it
# without depending on each other.
add_library(plexus_io src/hdf5.cpp src/files.cpp src/xdmf.cpp src/fluid_output.cpp
            src/cell_output.cpp src/snapshot.cpp src/csv.cpp src/checkpoint.cpp
            src/names.cpp src/checksum.cpp src/manifest.cpp)
add_library(plexus::io ALIAS plexus_io)
target_include_directories(plexus_io PUBLIC include PRIVATE src)
# SHA-256 of checkpoint files: libsodium (Debian libsodium-dev, a dependency of libzmq3-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
target_link_libraries(plexus_io PUBLIC plexus::common PRIVATE hdf5::hdf5 PkgConfig::SODIUM plexus::options)
