# Test suite. ctest labels are the folder names; every test has a timeout.
#   unit/          one component at a time
#   protocol/      codec + transport conformance, C++ <-> Python, solver dummies
#   case_files/    the bad-case corpus, run against the C++ and the Python reader
#   integration/   cosim with real or fake participants, fault injection
#   verification/  solvers against analytic answers and convergence rates
#   style/         formatting and project hygiene
#   setup/         the build set-up (a second configure changes nothing)
#   hard_cases/    scenes that try to break the coupled run (docs/STABILITY.md)
#   fuzz/          libFuzzer targets (built by the fuzz preset); here only their short run
include(${CMAKE_CURRENT_SOURCE_DIR}/TestHelpers.cmake)
# Tests link every project library that exists.
set(SANDCOSIM_TEST_LIBRARIES "")
foreach(lib sandcosim_protocol sandcosim_case sandcosim_transport sandcosim_cosim sandcosim_flow
            sandcosim_flow_participant sandcosim_dem sandcosim_dem_participant)
  if(TARGET ${lib})
    list(APPEND SANDCOSIM_TEST_LIBRARIES ${lib})
  endif()
endforeach()
foreach(folder unit protocol case_files integration verification cross_check style setup
               hard_cases)
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${folder})
    sandcosim_add_test_folder(${folder})
  endif()
endforeach()

# The fuzz targets' short run (bench/fuzz/run.py runs them at 1e6 inputs each): it builds the
# clang fuzz preset in build-fuzz, so it runs alone.
if(EXISTS ${CMAKE_SOURCE_DIR}/bench/fuzz/run.py)
  add_test(NAME fuzz.short COMMAND ${SANDCOSIM_PYTHON} ${CMAKE_SOURCE_DIR}/bench/fuzz/run.py
           --runs 30000 --out ${CMAKE_BINARY_DIR}/test_out/fuzz_short)
  set_tests_properties(fuzz.short PROPERTIES LABELS fuzz TIMEOUT 900 RUN_SERIAL TRUE)
endif()
