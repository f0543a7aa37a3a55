# A loaded state dem_solver made itself (dem.confinement) runs as it is, with a warning where a
# grain overlaps past half its radius (dem_loaded_state_test.py).
if(TARGET dem_solver)
  sandcosim_add_python_test(dem_loaded_state
                            ${CMAKE_CURRENT_SOURCE_DIR}/integration/dem_loaded_state_test.py
                            integration 300)
endif()
