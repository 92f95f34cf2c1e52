find_package(benchmark REQUIRED)
add_executable(sim_bench sim_bench.cc)
target_link_libraries(sim_bench PRIVATE hair::sim benchmark::benchmark)
hair_target_defaults(sim_bench)

add_executable(depth_codec_bench depth_codec_bench.cc)
target_link_libraries(depth_codec_bench PRIVATE hair::codec hair::sim hair_test_support benchmark::benchmark PkgConfig::ZSTD
  opencv_core opencv_imgcodecs)
target_include_directories(depth_codec_bench SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
hair_target_defaults(depth_codec_bench)

# The capture network's throughput: real hair-server, hair-node and hairctl processes.
add_executable(capture_bench capture_bench.cc)
target_link_libraries(capture_bench PRIVATE hair::codec hair::geometry hair::io hair::net hair_test_support nlohmann_json::nlohmann_json)
hair_target_defaults(capture_bench)
add_dependencies(capture_bench hair-server hair-node hairctl hair-keys HairSimDriver)

# The rig calibration's time on 20 board poses per pair, with and without the network refinement.
add_executable(calib_bench calib_bench.cc)
target_link_libraries(calib_bench PRIVATE hair::pipeline hair::calib hair::io CLI11::CLI11)
hair_target_defaults(calib_bench)
