# Flow verification extras.
# The Thiem convergence study generates four gmsh meshes.
set_tests_properties(verification.flow_thiem_test PROPERTIES TIMEOUT 300)

# The sample runs of flow_solver/app/flow_main.cpp: each case's expected answer (its README).
if(TARGET flow_solver)
  # radial_well: Thiem Q = 3.1514e-2 m^3/s (r_e = 0.03 m); its mesh of 2.5-3.5 mm triangles (a
  # few grains each, for the coupled run) is 3.2e-3 above it: the regex allows 3.14-3.169e-2.
  add_test(NAME verification.flow_program_radial_well
           COMMAND ${SANDCOSIM_PYTHON} ${CMAKE_SOURCE_DIR}/tests/expect_output.py
                   "flux well +\\+3\\.1[456][0-9]*e-02 m\\^3/s"
                   $<TARGET_FILE:flow_solver> --standalone ${CMAKE_SOURCE_DIR}/cases/radial_well/case.toml
                   --out ${CMAKE_BINARY_DIR}/test_out/flow_radial_well)
  set_tests_properties(verification.flow_program_radial_well PROPERTIES LABELS verification
    TIMEOUT 120)
  # layered: series bands, Q = k_harmonic t H dp / (mu L) = 1.2419411617e-4 m^3/s, exact for P1.
  add_test(NAME verification.flow_program_layered
           COMMAND ${SANDCOSIM_PYTHON} ${CMAKE_SOURCE_DIR}/tests/expect_output.py
                   "flux right +\\+1\\.24194116[0-9]*e-04 m\\^3/s"
                   $<TARGET_FILE:flow_solver> --standalone ${CMAKE_SOURCE_DIR}/cases/layered/case.toml
                   --out ${CMAKE_BINARY_DIR}/test_out/flow_layered)
  set_tests_properties(verification.flow_program_layered PROPERTIES LABELS verification
    TIMEOUT 120)
endif()
# A misspelled option is refused (not ignored), with the option named.
if(TARGET flow_solver)
  add_test(NAME verification.flow_program_refuses_unknown_options
           COMMAND ${SANDCOSIM_PYTHON} -c "import subprocess, sys; r = subprocess.run([sys.argv[1], '--outt', 'x'], capture_output=True, text=True); sys.exit(0 if r.returncode != 0 and '--outt' in r.stdout + r.stderr else 1)" $<TARGET_FILE:flow_solver>)
  set_tests_properties(verification.flow_program_refuses_unknown_options PROPERTIES
    LABELS verification TIMEOUT 60)
endif()
