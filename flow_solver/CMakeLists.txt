# flow_solver/: the C++ finite-element Darcy model (the default fluid participant).
file(GLOB flow_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(flow_sources)
  add_library(sandcosim_flow STATIC ${flow_sources})
  add_library(sandcosim::flow ALIAS sandcosim_flow)
  target_include_directories(sandcosim_flow PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(sandcosim_flow PUBLIC sandcosim_coupler Eigen3::Eigen PRIVATE sandcosim_flags)
endif()
