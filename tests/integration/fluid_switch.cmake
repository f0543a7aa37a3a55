# cosim --fluid / --shadow (issue 5): radial_well with a FEniCSx shadow, and the transient model
# closing the fluid_mass check. Exit 77 (skipped) when dolfinx cannot be imported.
sandcosim_add_python_test(fluid_switch ${CMAKE_CURRENT_SOURCE_DIR}/integration/fluid_switch_test.py
                          integration 600)
