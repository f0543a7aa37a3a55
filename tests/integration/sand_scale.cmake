# bench/sand_scale at the case's own size: the benchmark still runs and its row is whole.
if(TARGET dem_solver AND TARGET cosim AND TARGET flow_solver)
  sandcosim_add_python_test(sand_scale ${CMAKE_CURRENT_SOURCE_DIR}/integration/sand_scale_test.py
                            integration 600)
endif()
