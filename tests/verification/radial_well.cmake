# cases/radial_well end to end through cosim (issue 7): dem_solver + flow_solver + the FEniCSx
# shadow, conservation checks at every window, the fluid force on the grains against Thiem.
if(TARGET dem_solver AND TARGET cosim AND TARGET flow_solver)
  sandcosim_add_python_test(radial_well_cosim
                            ${CMAKE_CURRENT_SOURCE_DIR}/verification/radial_well_cosim_test.py
                            verification 600)
endif()
# The same case with LAMMPS as the DEM (dem_solver/lammps): the same assertions.
if(TARGET lammps_dem AND TARGET cosim AND TARGET flow_solver)
  sandcosim_add_python_test(radial_well_cosim_lammps
                            ${CMAKE_CURRENT_SOURCE_DIR}/verification/radial_well_cosim_test.py
                            verification 600)
  set_property(TEST verification.radial_well_cosim_lammps APPEND PROPERTY ENVIRONMENT
               "SANDCOSIM_DEM=lammps")
endif()
