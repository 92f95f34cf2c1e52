find_package(benchmark REQUIRED)
add_executable(sim_bench sim_bench.cc)
target_link_libraries(sim_bench PRIVATE hair::sim benchmark::benchmark)
hair_target_defaults(sim_bench)

add_executable(depth_codec_bench depth_codec_bench.cc)
target_link_libraries(depth_codec_bench PRIVATE hair::codec hair::sim hair_test_support benchmark::benchmark PkgConfig::ZSTD
  opencv_core opencv_imgcodecs)
target_include_directories(depth_codec_bench SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
hair_target_defaults(depth_codec_bench)
