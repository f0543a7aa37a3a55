# Coupled verification cases through cosim + dem_solver + flow_solver (issue 7):
# cases/seepage_bed (Darcy flux and fluid force on a fixed bed) and cases/heave_onset
# (the bed stays at 0.9 of the critical gradient, lifts at 1.1).
if(TARGET cosim AND TARGET dem_solver AND TARGET flow_solver)
  sandcosim_add_python_test(coupled_seepage_bed
                            ${CMAKE_CURRENT_SOURCE_DIR}/verification/coupled_seepage_bed_test.py
                            verification 300)
  sandcosim_add_python_test(coupled_heave_onset
                            ${CMAKE_CURRENT_SOURCE_DIR}/verification/coupled_heave_onset_test.py
                            verification 300)
endif()
# The same two cases with LAMMPS as the DEM (dem_solver/lammps): the same assertions.
if(TARGET cosim AND TARGET lammps_dem AND TARGET flow_solver)
  foreach(case seepage_bed heave_onset)
    sandcosim_add_python_test(coupled_${case}_lammps
                              ${CMAKE_CURRENT_SOURCE_DIR}/verification/coupled_${case}_test.py
                              verification 300)
    set_property(TEST verification.coupled_${case}_lammps APPEND PROPERTY ENVIRONMENT
                 "SANDCOSIM_DEM=lammps")
  endforeach()
endif()
# coupling.scheme = "pipelined" against "staggered" on cases/radial_well (issue 7's cost of
# coupling): the same conservation checks closing, a lag of exactly one window, the DEM's path
# in /timing.
if(TARGET cosim AND TARGET dem_solver AND TARGET flow_solver)
  sandcosim_add_python_test(coupled_pipelined
                            ${CMAKE_CURRENT_SOURCE_DIR}/verification/coupled_pipelined_test.py
                            verification 400)
endif()
