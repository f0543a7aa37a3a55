# The case-file corpus (good/ and bad/ against coupler/case/schema; types/ against its own schema)
# run through both readers: corpus_test (C++ gtest, built from *_test.cpp), test_corpus.py
# (Python), and cross_check.py, which compares the two readers file by file through case_dump.
add_executable(case_dump ${CMAKE_CURRENT_LIST_DIR}/case_dump.cpp)
target_link_libraries(case_dump PRIVATE sandcosim_case sandcosim_flags)

sandcosim_add_python_test(corpus_py ${CMAKE_CURRENT_LIST_DIR}/test_corpus.py case_files 60)
sandcosim_add_python_test(cross_check ${CMAKE_CURRENT_LIST_DIR}/cross_check.py case_files 120
                          ${CMAKE_BINARY_DIR}/bin/case_dump)
if(TARGET cosim AND TARGET flow_solver AND TARGET dem_solver)
  sandcosim_add_python_test(programs_agree ${CMAKE_CURRENT_LIST_DIR}/programs_agree_test.py
                            case_files 120)
endif()
