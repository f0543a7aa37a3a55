# The cosim program; its internals (plan, process control, windows, conservation checks,
# recorder) are a library so the tests reach them.
file(GLOB cosim_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(sandcosim_cosim STATIC ${cosim_sources})
add_library(sandcosim::cosim ALIAS sandcosim_cosim)
target_include_directories(sandcosim_cosim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sandcosim_cosim PUBLIC sandcosim_transport sandcosim_case sandcosim_hdf5
                                      PRIVATE sandcosim_flags)
add_executable(cosim app/cosim_main.cpp)
target_link_libraries(cosim PRIVATE sandcosim_cosim sandcosim_flags)
