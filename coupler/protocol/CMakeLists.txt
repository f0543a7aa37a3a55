# SCP/1's messages, codec and coupling mesh (PROTOCOL.md): no ZeroMQ, no case files.
file(GLOB protocol_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(sandcosim_protocol STATIC ${protocol_sources})
add_library(sandcosim::protocol ALIAS sandcosim_protocol)
target_include_directories(sandcosim_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sandcosim_protocol PRIVATE sandcosim_flags)
