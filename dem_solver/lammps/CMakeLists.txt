# lammps_dem: LAMMPS (Debian's liblammps-dev, its C library) as the DEM participant.
find_package(LAMMPS REQUIRED)
add_executable(lammps_dem ${CMAKE_CURRENT_SOURCE_DIR}/lammps_dem.cpp)
target_link_libraries(lammps_dem PRIVATE sandcosim_dem_participant LAMMPS::lammps MPI::MPI_CXX
                                         sandcosim_flags)
