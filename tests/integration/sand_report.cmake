# scripts/sand_report.py on a scene without bonds or a loading ring.
sandcosim_add_python_test(sand_report ${CMAKE_CURRENT_SOURCE_DIR}/integration/sand_report_test.py
                          integration 240)
