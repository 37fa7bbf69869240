# The output and checkpoint library: HDF5 snapshots with XDMF indices, CSV time series,
# checkpoints. It takes plain arrays, so the fluid and membrane processes both use it
# without depending on each other.
# One process links one HDF5 (the serial and the parallel library export the same symbols), so the
# pieces without HDF5 are a library of their own (plexus::io_files, all the participant library
# needs), and the HDF5 pieces are built twice: plexus::io against the serial HDF5 for everything,
# plexus::io_mpi against the parallel one, with the writer of fluid snapshots on several ranks,
# for plexus-fluid alone (docs/fluid.md, "Output on several ranks").
add_library(plexus_io_files src/files.cpp src/csv.cpp src/names.cpp src/checksum.cpp)
add_library(plexus::io_files ALIAS plexus_io_files)
target_include_directories(plexus_io_files PUBLIC include PRIVATE src)
# SHA-256 of checkpoint files: libsodium (Debian libsodium-dev, a dependency of libzmq3-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
target_link_libraries(plexus_io_files PUBLIC plexus::common PRIVATE PkgConfig::SODIUM plexus::options)

set(PLEXUS_IO_HDF5_SOURCES src/hdf5.cpp src/xdmf.cpp src/fluid_output.cpp src/cell_output.cpp src/snapshot.cpp
                           src/checkpoint.cpp src/manifest.cpp)
add_library(plexus_io ${PLEXUS_IO_HDF5_SOURCES})
add_library(plexus::io ALIAS plexus_io)
target_include_directories(plexus_io PUBLIC include PRIVATE src)
target_link_libraries(plexus_io PUBLIC plexus::io_files PRIVATE hdf5::hdf5 plexus::options)

if(PLEXUS_MPI)
  add_library(plexus_io_mpi ${PLEXUS_IO_HDF5_SOURCES} src/fluid_output_mpi.cpp)
  add_library(plexus::io_mpi ALIAS plexus_io_mpi)
  target_include_directories(plexus_io_mpi PUBLIC include PRIVATE src)
  target_link_libraries(plexus_io_mpi PUBLIC plexus::io_files MPI::MPI_CXX PRIVATE plexus::hdf5_mpi plexus::options)
endif()
