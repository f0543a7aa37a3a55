# dem_solver as a program (standalone runs, input errors, packings, cosim participant).
if(TARGET dem_solver)
  sandcosim_add_python_test(dem_app ${CMAKE_CURRENT_SOURCE_DIR}/verification/dem_app_test.py
                            verification 600)
endif()
