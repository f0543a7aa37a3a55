# Python with the packages Debian installs (numpy, pyzmq, h5py, dolfinx): never the python3
# first on PATH, which may be another interpreter.
set(SANDCOSIM_PYTHON /usr/bin/python3 CACHE FILEPATH "Python interpreter with Debian's packages")
# coupler/python for the sandcosim package, tests/ for strict_unittest (every test file ends
# through it, so a skip shows as a skip).
set(SANDCOSIM_PYTHONPATH ${CMAKE_SOURCE_DIR}/coupler/python:${CMAKE_SOURCE_DIR}/tests)

# One GoogleTest executable per *_test.cpp in a folder, labelled with the folder name.
# Every test gets a timeout (TIMEOUT_<name> may be set before to override 120 s).
function(sandcosim_add_test_folder folder)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cpp)
  foreach(src ${sources})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE GTest::gtest_main GTest::gmock sandcosim_flags
                          ${SANDCOSIM_TEST_LIBRARIES})
    target_compile_definitions(${name} PRIVATE
      SANDCOSIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}" SANDCOSIM_BINARY_DIR="${CMAKE_BINARY_DIR}"
      SANDCOSIM_PYTHON="${SANDCOSIM_PYTHON}")
    set(timeout 120)
    if(DEFINED TIMEOUT_${name})
      set(timeout ${TIMEOUT_${name}})
    endif()
    add_test(NAME ${folder}.${name} COMMAND ${name})
    set_tests_properties(${folder}.${name} PROPERTIES LABELS ${folder} TIMEOUT ${timeout}
      WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  endforeach()
  # A folder adds its other tests (Python, scripts, extra targets) in *.cmake files.
  file(GLOB extras CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cmake)
  foreach(extra ${extras})
    include(${extra})
  endforeach()
endfunction()

# A Python unittest script as a ctest test. Exit code 77 means skipped (e.g. dolfinx missing).
function(sandcosim_add_python_test name script label timeout)
  add_test(NAME ${label}.${name} COMMAND ${SANDCOSIM_PYTHON} ${script} ${ARGN})
  set_tests_properties(${label}.${name} PROPERTIES LABELS ${label} TIMEOUT ${timeout}
    SKIP_RETURN_CODE 77 WORKING_DIRECTORY ${CMAKE_BINARY_DIR}
    ENVIRONMENT "PYTHONPATH=${SANDCOSIM_PYTHONPATH};SANDCOSIM_BINARY_DIR=${CMAKE_BINARY_DIR};SANDCOSIM_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
endfunction()
