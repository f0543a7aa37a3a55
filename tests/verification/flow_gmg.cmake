# flow_solver --standalone on a case with flow.mesh.refinements = 2 and solver.type = cg_gmg:
# the hierarchy is built from the case, mesh.msh is written, cg_gmg converges (at most 12
# iterations from the mean boundary pressure, as in flow_gmg_test), and the well flux is
# within the radial_well mesh's 3.2e-3 of Thiem's 3.1514e-2 m^3/s.
if(TARGET flow_solver)
  add_test(NAME verification.flow_program_gmg
           COMMAND ${SANDCOSIM_PYTHON} ${CMAKE_SOURCE_DIR}/tests/expect_output.py
                   "cg_gmg: ([1-9]|1[0-2]) iterations.*flux well +\\+3\\.1[456][0-9]*e-02"
                   $<TARGET_FILE:flow_solver> --standalone ${CMAKE_CURRENT_LIST_DIR}/flow_gmg_case.toml
                   --out ${CMAKE_BINARY_DIR}/test_out/flow_gmg)
  set_tests_properties(verification.flow_program_gmg PROPERTIES LABELS verification TIMEOUT 120)
endif()
