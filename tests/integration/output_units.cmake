# The units attribute of every physical dataset of a coupled run's HDF5 files.
sandcosim_add_python_test(output_units ${CMAKE_CURRENT_SOURCE_DIR}/integration/output_units_test.py
                          integration 300)
