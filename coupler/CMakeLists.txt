# coupler/: the protocol (codec, transport), case files and coupling mesh, shared by every
# participant; and the cosim program, which starts, schedules and checks them.
file(GLOB coupler_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(sandcosim_coupler STATIC ${coupler_sources})
add_library(sandcosim::coupler ALIAS sandcosim_coupler)
target_include_directories(sandcosim_coupler PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sandcosim_coupler PUBLIC sandcosim_zmq PkgConfig::TOMLPP Threads::Threads
                                        PRIVATE sandcosim_flags)
# The schema both case readers share; the C++ reader finds it here at run time.
target_compile_definitions(sandcosim_coupler PRIVATE
  SANDCOSIM_SCHEMA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/schema")

# cosim internals (schedule, conservation checks, recorder, process control) as a library so
# tests reach them.
file(GLOB cosim_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/cosim/*.cpp)
if(cosim_sources)
  add_library(sandcosim_cosim STATIC ${cosim_sources})
  add_library(sandcosim::cosim ALIAS sandcosim_cosim)
  target_include_directories(sandcosim_cosim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(sandcosim_cosim PUBLIC sandcosim_coupler sandcosim_hdf5 PRIVATE sandcosim_flags)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/app/cosim_main.cpp)
  add_executable(cosim app/cosim_main.cpp)
  target_link_libraries(cosim PRIVATE sandcosim_cosim sandcosim_flags)
endif()
