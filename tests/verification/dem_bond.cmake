# The bonded perforation case at three bond strengths (dem_solver as a program).
if(TARGET dem_solver)
  sandcosim_add_python_test(dem_bond_perforation
                            ${CMAKE_CURRENT_SOURCE_DIR}/verification/dem_bond_perforation_test.py
                            verification 300)
endif()
