# dem_solver's coupling maps through cosim + fake_fluid (conservation checks closing, broken-map
# failure).
if(TARGET dem_solver AND TARGET cosim)
  sandcosim_add_python_test(dem_map_cosim ${CMAKE_CURRENT_SOURCE_DIR}/verification/dem_map_cosim_test.py
                            verification 300)
endif()
