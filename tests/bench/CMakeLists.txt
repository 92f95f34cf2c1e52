find_package(benchmark REQUIRED)
add_executable(sim_bench sim_bench.cc)
target_link_libraries(sim_bench PRIVATE hair::sim benchmark::benchmark)
hair_target_defaults(sim_bench)
