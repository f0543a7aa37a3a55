# tests/cross_check: the C++ flow_solver against the FEniCSx reference (flow_fenicsx), offline
# (both --standalone on one case), live (both as participants of one scripted cosim) and in a
# real cosim run (flow.model = "fenicsx" as the primary, the C++ solver as the shadow).
# They report skipped (77) when dolfinx cannot be imported or a program is not built.
foreach(script fenicsx_offline fenicsx_live fenicsx_cosim)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cross_check/${script}.py)
    sandcosim_add_python_test(${script} ${CMAKE_CURRENT_SOURCE_DIR}/cross_check/${script}.py
                              cross_check 300)
  endif()
endforeach()
