# The LAMMPS DEM participant under MPI (with the FEniCSx fluid) and its refusals (what it runs:
# verification/coupled_cases.cmake, radial_well.cmake).
if(TARGET cosim AND TARGET lammps_dem AND TARGET flow_solver)
  sandcosim_add_python_test(lammps_dem
                            ${CMAKE_CURRENT_SOURCE_DIR}/integration/lammps_dem_test.py
                            integration 300)
endif()
# Participants on separate hosts: each in a network namespace of its own, over tcp + CURVE.
if(TARGET cosim AND TARGET lammps_dem AND TARGET flow_solver)
  sandcosim_add_python_test(separate_hosts
                            ${CMAKE_CURRENT_SOURCE_DIR}/integration/separate_hosts_test.py
                            integration 300)
endif()
