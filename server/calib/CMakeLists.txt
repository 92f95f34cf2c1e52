# Calibration (thesis §3.1, §3.3): board detection, intrinsics and stereo extrinsics through
# OpenCV. OpenCV stays in the .cc files; the headers take plain data.
hair_library(calib
  SOURCES board_views.cc intrinsics.cc rig.cc pairwise.cc
  PUBLIC_LINK hair::core hair::io
  PRIVATE_LINK opencv_core opencv_imgproc opencv_calib3d)
target_include_directories(hair_calib SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
