# dem_solver/: the 2-D discrete element model of sand grains.
file(GLOB dem_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/*/*.cpp)
if(dem_sources)
  add_library(sandcosim_dem STATIC ${dem_sources})
  add_library(sandcosim::dem ALIAS sandcosim_dem)
  target_include_directories(sandcosim_dem PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(sandcosim_dem PUBLIC sandcosim_coupler OpenMP::OpenMP_CXX PRIVATE sandcosim_flags)
endif()
