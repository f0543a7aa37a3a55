# The polygon contact benchmark (README.md).
add_executable(bench_dem_polygons bench_dem_polygons.cpp)
target_link_libraries(bench_dem_polygons PRIVATE sandcosim_dem sandcosim_flags)
set_target_properties(bench_dem_polygons PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
