# scripts/plot_run.py and sand_report.py on a real coupled run.
sandcosim_add_python_test(plot_run ${CMAKE_CURRENT_SOURCE_DIR}/integration/plot_run_test.py
                          integration 240)
