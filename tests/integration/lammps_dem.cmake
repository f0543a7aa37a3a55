# The LAMMPS DEM participant's refusals (what it runs: verification/coupled_cases.cmake).
if(TARGET cosim AND TARGET lammps_dem AND TARGET flow_solver)
  sandcosim_add_python_test(lammps_dem_refusals
                            ${CMAKE_CURRENT_SOURCE_DIR}/integration/lammps_dem_test.py
                            integration 120)
endif()
