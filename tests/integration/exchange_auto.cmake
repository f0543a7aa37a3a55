# coupling.exchange_every = "auto" through cosim: the DEM chooses each window's length, the
# POROSITY that ends a window carries it, cosim records it, the schedule repeats on a rerun.
if(TARGET dem_solver AND TARGET cosim AND TARGET flow_solver)
  sandcosim_add_python_test(exchange_auto ${CMAKE_CURRENT_SOURCE_DIR}/integration/exchange_auto_test.py
                            integration 300)
endif()
