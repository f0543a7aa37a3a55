# tests/verification: the FEniCSx reference model (flow_solver/fenicsx) against the Thiem
# solution and its index maps on 1 and 2 MPI ranks. Skipped (77) where dolfinx is missing.
foreach(script fenicsx_thiem fenicsx_index_maps fenicsx_inputs fenicsx_solvers)
  sandcosim_add_python_test(${script} ${CMAKE_CURRENT_SOURCE_DIR}/verification/${script}.py
                            verification 300)
endforeach()
