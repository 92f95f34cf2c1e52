add_executable(sim_bench sim_bench.cc)
target_link_libraries(sim_bench PRIVATE hair::sim benchmark::benchmark)
hair_target_defaults(sim_bench)

add_executable(dslr_bench dslr_bench.cc)
target_link_libraries(dslr_bench PRIVATE hair::sim benchmark::benchmark)
hair_target_defaults(dslr_bench)

add_executable(depth_codec_bench depth_codec_bench.cc)
target_link_libraries(depth_codec_bench PRIVATE hair::codec hair::sim hair_test_support benchmark::benchmark PkgConfig::ZSTD
  hair::opencv)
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

# Point-to-plane ICP beside PCL's IterativeClosestPointWithNormals and, where libopen3d-dev is
# installed, Open3D's RegistrationICP, on the same clouds in the same run.
add_executable(icp_bench icp/icp_bench.cc icp/pcl_peer.cc icp/open3d_peer.cc)
target_link_libraries(icp_bench PRIVATE hair::fusion hair::export hair_test_support hair_test_scans CLI11::CLI11 hair::pcl)
if(Open3D_FOUND)
  target_link_libraries(icp_bench PRIVATE Open3D::Open3D)
  set_source_files_properties(icp/open3d_peer.cc PROPERTIES COMPILE_DEFINITIONS HAIR_HAVE_OPEN3D)
  message(STATUS "icp_bench: Open3D ${Open3D_VERSION} found, its ICP runs beside ours")
else()
  message(STATUS "icp_bench: Open3D not found (libopen3d-dev), its ICP is left out")
endif()
hair_target_defaults(icp_bench)

# The fusion stage on one session, with and without its ICP refinement.
add_executable(fusion_bench fusion_bench.cc)
target_link_libraries(fusion_bench PRIVATE hair::pipeline hair::fusion hair::io CLI11::CLI11)
hair_target_defaults(fusion_bench)

# Issue 13's 2D hair segmentation: the thesis's method beside the default, IoU and time per DSLR
# photo, on simulated sessions (with the fused head region) and on real photos.
add_executable(segmentation_bench segmentation_bench.cc)
target_link_libraries(segmentation_bench PRIVATE hair::strands hair::eval hair::export hair::pipeline hair::codec hair::io CLI11::CLI11)
hair_target_defaults(segmentation_bench)

# Automatic 2D strands on a simulated session: time per view and 2D precision against the truth,
# beside the same run without the orientation field's refinement pass.
add_executable(trace2d_bench trace2d_bench.cc)
target_link_libraries(trace2d_bench PRIVATE hair::strands hair::eval hair::calib hair::export hair::io hair::codec CLI11::CLI11
  nlohmann_json::nlohmann_json hair::opencv)
hair_target_defaults(trace2d_bench)
# Issue 13 stages 2, 3 and 5 on simulated sessions: hair points, skull error, lifting check.
add_executable(hair_lift_bench hair_lift_bench.cc)
target_link_libraries(hair_lift_bench PRIVATE hair::strands hair::eval hair::io hair::codec hair::sim CLI11::CLI11 nlohmann_json::nlohmann_json)
hair_target_defaults(hair_lift_bench)
# Connection accuracy and the time of connection analysis, smoothing and the merge, on synthetic
# occlusions cut into a simulator truth's strands.
add_executable(strand_curves_bench strand_curves_bench.cc)
target_link_libraries(strand_curves_bench PRIVATE hair::strands hair::eval hair::io CLI11::CLI11)
hair_target_defaults(strand_curves_bench)
# CompareStrands on a full head (30,000 true strands against 5,000), beside the radius-only search it replaced.
add_executable(strand_metrics_bench strand_metrics_bench.cc)
target_link_libraries(strand_metrics_bench PRIVATE hair::eval hair::geometry hair::io CLI11::CLI11)
hair_target_defaults(strand_metrics_bench)

# Issue 13's speed target: the whole strand stage on a fused session, default and thesis segmentation.
add_executable(strands_bench strands_bench.cc)
target_link_libraries(strands_bench PRIVATE hair::pipeline CLI11::CLI11)
hair_target_defaults(strands_bench)

# Issue 14's render target: the export and render stages (real Blender) on one reconstruction folder.
add_executable(render_bench render_bench.cc)
target_link_libraries(render_bench PRIVATE hair::pipeline hair::core CLI11::CLI11)
hair_target_defaults(render_bench)
