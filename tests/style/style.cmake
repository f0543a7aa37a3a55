# Project hygiene: C++ formatting, and docs/CASE_FORMAT.md matching the case schema.
sandcosim_add_python_test(clang_format ${CMAKE_CURRENT_LIST_DIR}/check_format.py style 300)
sandcosim_add_python_test(case_format_doc ${CMAKE_SOURCE_DIR}/scripts/gen_case_format.py style 60
                          --check)
sandcosim_add_python_test(skip_accounting ${CMAKE_CURRENT_LIST_DIR}/skip_accounting_test.py style 60)
