# bench/speed_vs_error --quick: the study's own pipeline (variants, runs, errors on another
# mesh, table, Pareto plots, recommendation) on a 400-step radial_well.
if(TARGET dem_solver AND TARGET cosim AND TARGET flow_solver)
  sandcosim_add_python_test(speed_vs_error ${CMAKE_CURRENT_SOURCE_DIR}/integration/speed_vs_error_test.py
                            integration 300)
endif()
