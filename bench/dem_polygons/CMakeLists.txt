# The polygon contact benchmark (README.md).
add_executable(bench_dem_polygons bench_dem_polygons.cpp)
target_link_libraries(bench_dem_polygons PRIVATE sandcosim_dem sandcosim_flags)
set_target_properties(bench_dem_polygons PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# Polygon collision per pair against Box2D 2.4 (Debian's libbox2d-dev), built when it is there.
find_path(BOX2D_INCLUDE_DIR box2d/box2d.h)
find_library(BOX2D_LIBRARY box2d)
if(BOX2D_INCLUDE_DIR AND BOX2D_LIBRARY)
  add_executable(bench_polygon_pairs bench_polygon_pairs.cpp)
  target_include_directories(bench_polygon_pairs SYSTEM PRIVATE ${BOX2D_INCLUDE_DIR})
  target_link_libraries(bench_polygon_pairs PRIVATE sandcosim_dem ${BOX2D_LIBRARY} sandcosim_flags)
  set_target_properties(bench_polygon_pairs PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
endif()
