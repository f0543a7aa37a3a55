# scripts/sand_study.py's checks of a study file, scripts/lab_test.py's of its options.
sandcosim_add_python_test(study_scripts_input
                          ${CMAKE_CURRENT_SOURCE_DIR}/integration/study_scripts_input_test.py
                          integration 120)
