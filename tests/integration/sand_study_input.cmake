# scripts/sand_study.py's checks of a study file.
sandcosim_add_python_test(sand_study_input ${CMAKE_CURRENT_SOURCE_DIR}/integration/sand_study_input_test.py
                          integration 120)
