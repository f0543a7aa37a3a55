# Every third-party library comes from Debian (scripts/install-deps installs them).
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# libzmq by its header and library, not pkg-config: its .pc file carries
# `-isystem /usr/include/mit-krb5` (Kerberos, which zmq.h does not need), and pkg_check_modules
# files that flag differently on a first and a later configure, which changed every target's
# flags and rebuilt the project on the second `cmake --preset` (tests/setup checks this).
find_path(ZMQ_INCLUDE_DIR zmq.h REQUIRED)
find_library(ZMQ_LIBRARY zmq REQUIRED)
find_path(CPPZMQ_INCLUDE_DIR zmq.hpp REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(MPI REQUIRED COMPONENTS C CXX)
pkg_check_modules(HYPRE IMPORTED_TARGET hypre)
find_library(GMSH_LIBRARY gmsh REQUIRED)
find_path(GMSH_INCLUDE_DIR gmsh.h REQUIRED)
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark QUIET)

add_library(sandcosim_hdf5 INTERFACE)
target_include_directories(sandcosim_hdf5 INTERFACE ${HDF5_INCLUDE_DIRS})
target_link_libraries(sandcosim_hdf5 INTERFACE ${HDF5_LIBRARIES})
target_compile_definitions(sandcosim_hdf5 INTERFACE ${HDF5_DEFINITIONS})

add_library(sandcosim_zmq INTERFACE)
target_include_directories(sandcosim_zmq INTERFACE ${ZMQ_INCLUDE_DIR} ${CPPZMQ_INCLUDE_DIR})
target_link_libraries(sandcosim_zmq INTERFACE ${ZMQ_LIBRARY})
