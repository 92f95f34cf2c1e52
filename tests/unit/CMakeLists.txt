hair_test(proto_test SOURCES proto/envelope_test.cc LINK hair::proto hair::io LABELS unit)
hair_test(core_test SOURCES core/status_test.cc core/rigid_transform_test.cc core/summary_test.cc LINK hair::core LABELS unit)
hair_test(geometry_test SOURCES geometry/camera_test.cc geometry/depth_test.cc geometry/nearest_points_test.cc geometry/ellipsoid_test.cc LINK hair::geometry LABELS unit)
hair_test(geometry_realdata_test SOURCES geometry/depth_realdata_test.cc LINK hair::geometry hair::opencv hair::pcl LABELS realdata)
hair_test(io_test SOURCES io/session_store_test.cc io/rig_calibration_test.cc io/ply_test.cc io/hair_format_test.cc
  io/strands_json_test.cc LINK hair::io LABELS unit)
hair_test(io_annotations_test SOURCES io/strand_annotations_test.cc io/strand_visibility_test.cc LINK hair::io LABELS unit)
hair_test(io_realdata_test SOURCES io/hair_format_realdata_test.cc io/ply_realdata_test.cc LINK hair::io LABELS realdata)
hair_test(sim_test SOURCES sim/rig_test.cc sim/hair_growth_test.cc sim/sensors_test.cc sim/board_test.cc
  LINK hair::sim LABELS unit)
hair_test(sim_render_test SOURCES sim/simulator_test.cc sim/sim_session_test.cc LINK hair::sim hair::eval hair::opencv LABELS unit)
hair_test(sim_realdata_test SOURCES sim/head_realdata_test.cc LINK hair::sim LABELS realdata)
hair_test(sim_scene_test SOURCES sim/scene_test.cc LINK hair::sim LABELS unit)
hair_test(sim_shading_test SOURCES sim/hair_shading_test.cc LINK hair::sim LABELS unit)
hair_test(eval_test SOURCES eval/strand_metrics_test.cc eval/surface_distance_test.cc eval/calibration_error_test.cc eval/dslr_mapping_test.cc
  eval/realism_test.cc eval/visible_strands_test.cc eval/annotation_synth_test.cc eval/root_metrics_test.cc LINK hair::eval LABELS unit)
hair_test(eval_realdata_test SOURCES eval/realism_realdata_test.cc LINK hair::eval hair::io LABELS realdata)
hair_test(export_test SOURCES export/contact_sheet_test.cc export/strand_obj_test.cc export/blender_scene_test.cc export/point_cloud_file_test.cc
  LINK hair::export hair::sim hair::geometry hair::opencv nlohmann_json::nlohmann_json LABELS unit)
hair_test(pipeline_test SOURCES pipeline/calibration_inputs_test.cc pipeline/fuse_session_test.cc pipeline/reconstruct_test.cc
  LINK hair::pipeline hair::sim nlohmann_json::nlohmann_json LABELS unit)
hair_test(net_test SOURCES net/clock_sync_test.cc net/wire_test.cc net/convert_test.cc LINK hair::net hair::proto LABELS unit)
hair_test(vision_test SOURCES vision/faces_test.cc LINK hair::vision LABELS unit)
hair_test(codec_test SOURCES codec/depth_codec_test.cc codec/jpeg_region_test.cc codec/image_codec_test.cc LINK hair::codec LABELS unit)
hair_test(node_test SOURCES node/frame_ring_test.cc node/camera_thread_test.cc node/capture_job_test.cc node/station_actor_test.cc
  node/station_test.cc node/openni2_driver/sim_uri_test.cc
  LINK hair::node_station hair::node_sim_uri hair::codec hair::geometry hair::sim LABELS unit)
hair_test(node_devices_test SOURCES node/devices/usb_devices_test.cc node/devices/jpeg_info_test.cc node/devices/v4l2_camera_test.cc
  node/devices/gphoto2_camera_test.cc node/devices/openni2_camera_test.cc LINK hair::node_devices hair::opencv LABELS unit
  FULL_LEAK_STACKS)
hair_test(node_sim_dslr_test SOURCES node/devices/sim_dslr_test.cc LINK hair::node_sim_dslr hair::node_devices LABELS unit)
hair_test(calib_test SOURCES calib/pairwise_test.cc calib/network_test.cc calib/intrinsics_test.cc calib/rig_test.cc calib/stereo_order_test.cc
  LINK hair::calib hair::sim LABELS unit)
# OpenCV's left/right chessboard photos (Debian package opencv-doc; issue 16 item 1).
hair_test(calib_realdata_test SOURCES calib/stereo_realdata_test.cc LINK hair::calib hair::pipeline LABELS realdata)
hair_test(fusion_test SOURCES fusion/icp_test.cc fusion/joint_icp_test.cc fusion/pose_graph_test.cc fusion/station_cloud_test.cc fusion/fuse_test.cc
  LINK hair::fusion hair::sim LABELS unit)
hair_test(fusion_realdata_test SOURCES fusion/bunny_realdata_test.cc fusion/face_box_realdata_test.cc
  LINK hair::fusion hair::export hair::pipeline hair::opencv LABELS realdata)
hair_test(global_registration_realdata_test SOURCES fusion/global_registration_realdata_test.cc fusion/joint_icp_realdata_test.cc
  LINK hair::fusion hair::export hair_test_scans hair::pcl LABELS realdata)
hair_test(service_test SOURCES service/station_registry_test.cc service/capture_coordinator_test.cc service/capture_session_test.cc
  service/operator_api_test.cc service/job_runner_test.cc service/reconstruct_job_test.cc LINK hair::service hair::codec LABELS unit)
hair_test(service_loopback_test SOURCES service/capture_server_test.cc service/operator_client_test.cc  # sockets on 127.0.0.1
  LINK hair::service hair::operator_client hair::codec LABELS integration)
hair_test(hair_trace_test SOURCES hair/orientation_test.cc hair/trace2d_test.cc eval/strand2d_metrics_test.cc
  LINK hair::strands hair::eval LABELS unit)
hair_test(hair_lift_test SOURCES hair/lifting_test.cc hair/skull_test.cc LINK hair::strands hair::eval LABELS unit)
hair_test(hair_curves_test SOURCES hair/spline_test.cc hair/connection_test.cc hair/smoothing_test.cc hair/merge_test.cc hair/roots_test.cc
  eval/connection_accuracy_test.cc LINK hair::strands hair::eval LABELS unit)
hair_test(hair_segmentation_test SOURCES hair/segmentation_test.cc LINK hair::strands hair::eval hair::export LABELS unit)
hair_test(hair_segmentation_realdata_test SOURCES hair/segmentation_realdata_test.cc LINK hair::strands hair::eval hair::codec hair::io LABELS realdata)
hair_test(hair_roots_realdata_test SOURCES hair/roots_realdata_test.cc LINK hair::strands hair::eval hair::io LABELS realdata)
# The accuracy and report stages on a tiny synthetic reconstruction folder (issue 14 item 4).
hair_test(report_test SOURCES pipeline/report_session_test.cc
  LINK hair::pipeline hair::export hair::codec hair::io hair::opencv OpenSSL::Crypto nlohmann_json::nlohmann_json LABELS unit)
hair_test(web_console_test SOURCES web/web_console_test.cc  # HTTP and sockets on 127.0.0.1
  LINK hair::web hair::service hair::io PkgConfig::HTTPLIB nlohmann_json::nlohmann_json LABELS integration)
