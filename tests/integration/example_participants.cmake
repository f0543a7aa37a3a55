# The minimal example participants (examples/participants, C++ and Python) coupled to the DEM.
if(TARGET dem_solver AND TARGET cosim AND TARGET column_fluid)
  sandcosim_add_python_test(example_participants
                            ${CMAKE_CURRENT_SOURCE_DIR}/integration/example_participants_test.py
                            integration 300)
endif()
