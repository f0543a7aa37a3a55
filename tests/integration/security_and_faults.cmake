# Participants over tcp with CURVE keys, and faults at random moments.
# Participants over tcp with CURVE keys (cosim keys, coupling.keys), through cosim.
if(TARGET dem_solver AND TARGET flow_solver AND TARGET cosim AND TARGET fake_dem)
  sandcosim_add_python_test(curve ${CMAKE_CURRENT_SOURCE_DIR}/integration/curve_test.py
                            integration 300)
endif()
# Faults at random moments (SIGKILL / SIGTERM / SIGSTOP to cosim and each real participant).
if(TARGET dem_solver AND TARGET flow_solver AND TARGET cosim)
  sandcosim_add_python_test(fault_trials ${CMAKE_CURRENT_SOURCE_DIR}/integration/fault_trials_test.py
                            integration 400)
endif()
