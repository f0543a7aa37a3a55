# flow_msh_reader_test writes MSH 2.2 files with gmsh itself, to compare the project's reader
# with what gmsh's API gives on gmsh's own files.
if(TARGET flow_msh_reader_test)
  target_include_directories(flow_msh_reader_test SYSTEM PRIVATE ${GMSH_INCLUDE_DIR})
  target_link_libraries(flow_msh_reader_test PRIVATE ${GMSH_LIBRARY})
endif()
sandcosim_add_python_test(fenicsx_mesh_read ${CMAKE_CURRENT_SOURCE_DIR}/unit/fenicsx_mesh_read_test.py
                          unit 120)
