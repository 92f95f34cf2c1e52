# Calibration (thesis §3.1, §3.3): board detection, intrinsics and stereo extrinsics through
# OpenCV, and the network refinement through Ceres. OpenCV and Ceres stay in the .cc files; the headers take plain data.
hair_library(calib
  SOURCES board_views.cc board_depth.cc dslr_map.cc intrinsics.cc network.cc rig.cc pairwise.cc
  PUBLIC_LINK hair::core hair::geometry
  PRIVATE_LINK hair::opencv Ceres::ceres)
