# The sand-production study (issue 14): cases A/B/C x three seeds coupled, B without fluid,
# the in-situ stress and the thick-walled-cylinder check, through scripts/sand_study.py.
if(TARGET cosim AND TARGET dem_solver AND TARGET flow_solver)
  sandcosim_add_python_test(sand_production
                            ${CMAKE_CURRENT_SOURCE_DIR}/verification/sand_production_test.py
                            verification 900)
endif()
# Checkpoint and restart of the coupled run: split = full, bitwise (issue 14).
if(TARGET cosim AND TARGET dem_solver AND TARGET flow_solver)
  sandcosim_add_python_test(checkpoint_restart
                            ${CMAKE_CURRENT_SOURCE_DIR}/verification/checkpoint_restart_test.py
                            verification 600)
endif()
# The virtual laboratory test and its predicted threshold.
if(TARGET dem_solver)
  sandcosim_add_python_test(sand_lab ${CMAKE_CURRENT_SOURCE_DIR}/verification/sand_lab_test.py
                            verification 600)
endif()
# The study with superquadric polygons against discs (cases/sand_production/polygon_study.toml).
if(TARGET cosim AND TARGET dem_solver AND TARGET flow_solver)
  sandcosim_add_python_test(sand_polygons
                            ${CMAKE_CURRENT_SOURCE_DIR}/verification/sand_polygons_test.py
                            verification 1500)
endif()
