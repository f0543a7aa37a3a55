# Scenes that try to break the coupled run (README.md here, docs/STABILITY.md).
if(TARGET cosim AND TARGET dem_solver AND TARGET flow_solver)
  sandcosim_add_python_test(suite ${CMAKE_CURRENT_SOURCE_DIR}/hard_cases/hard_cases_test.py
                            hard_cases 900)
endif()
