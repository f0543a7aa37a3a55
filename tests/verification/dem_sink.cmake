# The sink and domain limit in a coupled run: cosim's inventory check (dem_solver + fake_fluid).
if(TARGET dem_solver AND TARGET cosim)
  sandcosim_add_python_test(dem_sink_cosim
                            ${CMAKE_CURRENT_SOURCE_DIR}/verification/dem_sink_cosim_test.py
                            verification 300)
endif()
