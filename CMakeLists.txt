cmake_minimum_required(VERSION 3.25)
project(plexus VERSION 0.1.0 DESCRIPTION "Red blood cells in microvessels: LBM fluid + FEM membranes over ZeroMQ"
        LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PLEXUS_BUILD_TESTS "Build the GoogleTest suites" ON)
option(PLEXUS_BUILD_BENCH "Build the benchmarks in bench/" ON)
option(PLEXUS_NATIVE "Compile for this machine's CPU (-march=native)" ON)
# Build a subset while working on one component, e.g. -DPLEXUS_COMPONENTS="common;fluid".
set(PLEXUS_COMPONENTS "common;io;protocol;fluid;membrane;coupler" CACHE STRING "Components to build")

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(PNG REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(cppzmq REQUIRED)
# The fluid on several ranks (docs/fluid.md): OpenMPI from Debian (openmpi-bin, libopenmpi-dev).
find_package(MPI COMPONENTS CXX QUIET)
# Its output (docs/fluid.md, "Output on several ranks"): parallel HDF5 over MPI-IO, Debian's
# libhdf5-openmpi-dev. Found here by its own paths, never through FindHDF5 or pkg-config: those
# keep giving the serial libhdf5-dev that every other target links (Debian's hdf5.pc alternative
# switches to the MPI one when the package is installed; h5cc stays the serial wrapper).
find_path(PLEXUS_HDF5_MPI_INCLUDE_DIR H5FDmpio.h PATHS /usr/include/hdf5/openmpi NO_DEFAULT_PATH
          DOC "Headers of the parallel (OpenMPI) HDF5")
find_library(PLEXUS_HDF5_MPI_LIBRARY hdf5 PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/hdf5/openmpi NO_DEFAULT_PATH
             DOC "The parallel (OpenMPI) HDF5 library")
set(plexus_mpi_default OFF)
if(MPI_CXX_FOUND AND PLEXUS_HDF5_MPI_INCLUDE_DIR AND PLEXUS_HDF5_MPI_LIBRARY)
  set(plexus_mpi_default ON)
elseif(MPI_CXX_FOUND)
  message(STATUS "MPI found but no parallel HDF5 (libhdf5-openmpi-dev): plexus-fluid runs on one rank only")
endif()
option(PLEXUS_MPI "Build plexus-fluid as an MPI program (needs MPI and parallel HDF5)" ${plexus_mpi_default})
if(PLEXUS_MPI AND NOT MPI_CXX_FOUND)
  message(FATAL_ERROR "PLEXUS_MPI is ON but no MPI was found: install openmpi-bin and libopenmpi-dev, "
                      "or configure with -DPLEXUS_MPI=OFF")
endif()
if(PLEXUS_MPI AND NOT (PLEXUS_HDF5_MPI_INCLUDE_DIR AND PLEXUS_HDF5_MPI_LIBRARY))
  message(FATAL_ERROR "PLEXUS_MPI is ON but no parallel HDF5 was found: install libhdf5-openmpi-dev (or set "
                      "PLEXUS_HDF5_MPI_INCLUDE_DIR and PLEXUS_HDF5_MPI_LIBRARY), or configure with -DPLEXUS_MPI=OFF")
endif()
if(PLEXUS_MPI)
  add_library(plexus_hdf5_mpi INTERFACE)
  target_include_directories(plexus_hdf5_mpi SYSTEM INTERFACE ${PLEXUS_HDF5_MPI_INCLUDE_DIR})
  target_link_libraries(plexus_hdf5_mpi INTERFACE ${PLEXUS_HDF5_MPI_LIBRARY} MPI::MPI_CXX)
  add_library(plexus::hdf5_mpi ALIAS plexus_hdf5_mpi)
endif()
if(PLEXUS_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  enable_testing()
endif()

# Warnings and CPU flags are attached to targets through this interface library, never globally.
add_library(plexus_options INTERFACE)
target_compile_options(plexus_options INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter)
if(PLEXUS_NATIVE)
  target_compile_options(plexus_options INTERFACE -march=native)
  # GCC 12's AVX-512 intrinsics (Eigen's, on a CPU with AVX-512) warn that their own deliberately
  # undefined operands "may be used uninitialized" (GCC bug 105593, fixed in GCC 13): some 200
  # warnings of GCC's headers in the membrane's files, none of ours.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(plexus_options INTERFACE -Wno-maybe-uninitialized)
  endif()
endif()
add_library(plexus::options ALIAS plexus_options)

# plexus_test(<name> SOURCES ... LIBS ... [LABEL unit|integration|long] [TIMEOUT s])
# Every test case is registered with CTest with a label and a timeout.
function(plexus_test name)
  cmake_parse_arguments(T "" "LABEL;TIMEOUT" "SOURCES;LIBS" ${ARGN})
  if(NOT T_LABEL)
    set(T_LABEL unit)
  endif()
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 120)
  endif()
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main plexus::options)
  target_compile_definitions(${name} PRIVATE PLEXUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             PLEXUS_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} PROPERTIES LABELS ${T_LABEL} TIMEOUT ${T_TIMEOUT}
                       DISCOVERY_TIMEOUT 60)
endfunction()

set(PLEXUS_ALL_COMPONENTS common io protocol fluid membrane coupler)
foreach(component IN LISTS PLEXUS_ALL_COMPONENTS)
  if(component IN_LIST PLEXUS_COMPONENTS)
    if(component STREQUAL "protocol")
      add_subdirectory(coupler/protocol)
      add_subdirectory(coupler/transport)
      add_subdirectory(coupler/participant)
    elseif(component STREQUAL "coupler")
      add_subdirectory(coupler)
    else()
      add_subdirectory(${component})
    endif()
    if(PLEXUS_BUILD_TESTS AND EXISTS ${PROJECT_SOURCE_DIR}/tests/${component}/CMakeLists.txt)
      add_subdirectory(tests/${component})
    endif()
  endif()
endforeach()
if(PLEXUS_BUILD_BENCH AND EXISTS ${PROJECT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
