hair_test(proto_test SOURCES proto/envelope_test.cc LINK hair::proto hair::io LABELS unit)
hair_test(core_test SOURCES core/status_test.cc core/rigid_transform_test.cc LINK hair::core LABELS unit)
hair_test(geometry_test SOURCES geometry/camera_test.cc geometry/depth_test.cc LINK hair::geometry LABELS unit)
hair_test(geometry_realdata_test SOURCES geometry/depth_realdata_test.cc LINK hair::geometry hair::opencv hair::pcl LABELS realdata)
hair_test(io_test SOURCES io/session_store_test.cc io/rig_calibration_test.cc io/ply_test.cc io/hair_format_test.cc
  io/strands_json_test.cc LINK hair::io LABELS unit)
hair_test(io_realdata_test SOURCES io/hair_format_realdata_test.cc io/ply_realdata_test.cc LINK hair::io LABELS realdata)
hair_test(sim_test SOURCES sim/rig_test.cc sim/hair_growth_test.cc sim/sensors_test.cc sim/board_test.cc
  LINK hair::sim LABELS unit)
hair_test(sim_render_test SOURCES sim/simulator_test.cc sim/sim_session_test.cc LINK hair::sim hair::eval hair::opencv LABELS unit)
hair_test(sim_realdata_test SOURCES sim/head_realdata_test.cc LINK hair::sim LABELS realdata)
hair_test(eval_test SOURCES eval/strand_metrics_test.cc eval/surface_distance_test.cc eval/calibration_error_test.cc
  LINK hair::eval LABELS unit)
hair_test(export_test SOURCES export/contact_sheet_test.cc LINK hair::export hair::sim hair::opencv LABELS unit)
hair_test(pipeline_test SOURCES pipeline/calibration_inputs_test.cc pipeline/fuse_session_test.cc
  LINK hair::pipeline hair::sim nlohmann_json::nlohmann_json LABELS unit)
hair_test(net_test SOURCES net/clock_sync_test.cc net/wire_test.cc LINK hair::net LABELS unit)
hair_test(codec_test SOURCES codec/depth_codec_test.cc codec/jpeg_region_test.cc codec/image_codec_test.cc LINK hair::codec LABELS unit)
hair_test(node_test SOURCES node_sim_uri_test.cc LINK hair::node_sim_uri LABELS unit)
hair_test(node_core_test SOURCES node_frame_ring_test.cc LINK hair::node_core LABELS unit)
hair_test(node_usb_test SOURCES node_usb_test.cc LINK hair::node_devices LABELS unit)
hair_test(node_dslr_test SOURCES node_dslr_test.cc LINK hair::node_devices opencv_core opencv_imgcodecs LABELS unit)
target_include_directories(node_dslr_test SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
hair_test(calib_test SOURCES calib/pairwise_test.cc calib/network_test.cc LINK hair::calib LABELS unit)
hair_test(fusion_test SOURCES fusion/icp_test.cc fusion/pose_graph_test.cc fusion/station_cloud_test.cc fusion/fuse_test.cc
  LINK hair::fusion hair::sim LABELS unit)
hair_test(fusion_realdata_test SOURCES fusion/bunny_realdata_test.cc fusion/face_box_realdata_test.cc
  LINK hair::fusion hair::export hair::pipeline hair::opencv LABELS realdata)
