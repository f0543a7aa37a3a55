# dem_solver/: the 2-D discrete element model of sand grains.
file(GLOB dem_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/*/*.cpp)
if(dem_sources)
  add_library(sandcosim_dem STATIC ${dem_sources})
  add_library(sandcosim::dem ALIAS sandcosim_dem)
  target_include_directories(sandcosim_dem PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                             PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(sandcosim_dem PUBLIC sandcosim_coupler OpenMP::OpenMP_CXX sandcosim_hdf5
                        PkgConfig::TOMLPP PRIVATE sandcosim_flags)
  # -O3 for the force and integration loops (Release's default is -O2 in some generators).
  target_compile_options(sandcosim_dem PRIVATE $<$<CONFIG:Release>:-O3>)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/app/dem_main.cpp)
  add_executable(dem_solver app/dem_main.cpp)
  target_link_libraries(dem_solver PRIVATE sandcosim_dem sandcosim_flags)
endif()
