# The split of transport in coupling.h5 /timing (issue 7, cost of coupling): a real coupled run.
if(TARGET dem_solver AND TARGET cosim AND TARGET flow_solver)
  sandcosim_add_python_test(cosim_timing_split
                            ${CMAKE_CURRENT_SOURCE_DIR}/integration/cosim_timing_split_test.py
                            integration 300)
endif()
