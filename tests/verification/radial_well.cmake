# cases/radial_well end to end through cosim (issue 7): dem_solver + flow_solver + the FEniCSx
# shadow, conservation checks at every window, the fluid force on the grains against Thiem.
if(TARGET dem_solver AND TARGET cosim AND TARGET flow_solver)
  sandcosim_add_python_test(radial_well_cosim
                            ${CMAKE_CURRENT_SOURCE_DIR}/verification/radial_well_cosim_test.py
                            verification 600)
endif()
