# The case-file reader (coupler::Case) and the schema every reader shares.
file(GLOB case_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(sandcosim_case STATIC ${case_sources})
add_library(sandcosim::case ALIAS sandcosim_case)
target_include_directories(sandcosim_case PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sandcosim_case PUBLIC PkgConfig::TOMLPP PRIVATE sandcosim_flags)
# The C++ reader finds the schema here at run time (SANDCOSIM_SCHEMA_DIR overrides it).
target_compile_definitions(sandcosim_case PRIVATE
  SANDCOSIM_SCHEMA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/schema")
