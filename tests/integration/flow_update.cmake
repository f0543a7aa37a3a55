# flow.update = once | on_change through cosim (issue 7): solves and skipped solves counted by
# cosim (per-window line, end summary, coupling.h5), bitwise-reused pressure, cost shares.
if(TARGET dem_solver AND TARGET cosim AND TARGET flow_solver)
  sandcosim_add_python_test(flow_update ${CMAKE_CURRENT_SOURCE_DIR}/integration/flow_update_test.py
                            integration 300)
endif()
