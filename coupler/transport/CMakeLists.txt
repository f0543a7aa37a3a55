# The ZeroMQ transport (Hub, Link), CURVE key folders and the participant API.
file(GLOB transport_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(sandcosim_transport STATIC ${transport_sources})
add_library(sandcosim::transport ALIAS sandcosim_transport)
target_include_directories(sandcosim_transport PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sandcosim_transport PUBLIC sandcosim_protocol sandcosim_zmq Threads::Threads
                                          PRIVATE sandcosim_flags)
