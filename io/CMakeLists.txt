# The output and checkpoint library: HDF5 snapshots with XDMF indices, CSV time series,
# checkpoints. It takes plain arrays, so the fluid and membrane processes both use it
# without depending on each other.
add_library(plexus_io src/hdf5.cpp src/files.cpp src/xdmf.cpp src/fluid_output.cpp
            src/cell_output.cpp src/snapshot.cpp src/csv.cpp src/checkpoint.cpp)
add_library(plexus::io ALIAS plexus_io)
target_include_directories(plexus_io PUBLIC include PRIVATE src)
target_link_libraries(plexus_io PUBLIC plexus::common PRIVATE hdf5::hdf5 plexus::options)
