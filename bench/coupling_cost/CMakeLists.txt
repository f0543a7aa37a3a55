# map_bench: the mapping work of one exchange on the coupling_cost scene (README.md).
add_executable(map_bench map_bench.cpp)
target_link_libraries(map_bench PRIVATE sandcosim_dem sandcosim_flags)
