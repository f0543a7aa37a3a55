# tests/integration: cosim end to end with the test doubles (the scripted participant here and
# the solver dummies of tests/protocol). One ctest test per group so each has its own timeout.
foreach(group HundredWindows Faults DummyFaults Signals Setups Warnings)
  sandcosim_add_python_test(cosim_${group} ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_cosim.py
                            integration 180 ${group})
endforeach()
# The committed fake_* cases must stay valid and runnable.
foreach(case fake_pair fake_pair_py fake_shadow)
  if(EXISTS ${CMAKE_SOURCE_DIR}/cases/${case}/case.toml)
    add_test(NAME integration.cosim_case_${case}
             COMMAND cosim run ${CMAKE_SOURCE_DIR}/cases/${case}/case.toml --quiet
                     --out ${CMAKE_BINARY_DIR}/test_out/${case})
    set_tests_properties(integration.cosim_case_${case} PROPERTIES LABELS integration TIMEOUT 60)
  endif()
endforeach()
# cosim check runs each of the project's participants with --check: the run's verdict.
if(TARGET dem_solver AND TARGET flow_solver)
  sandcosim_add_python_test(cosim_check ${CMAKE_CURRENT_SOURCE_DIR}/integration/cosim_check_test.py
                            integration 300)
endif()
