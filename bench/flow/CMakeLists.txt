# The flow solver benchmark (bench/flow/README.md): time per exchange against Thiem error.
add_executable(flow_bench flow_bench.cpp)
target_link_libraries(flow_bench PRIVATE sandcosim_flow sandcosim_flags)
