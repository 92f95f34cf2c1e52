# Fusion (thesis §3.2, §3.3.2): station clouds, background removal, point-to-plane ICP, the pose
# graph and the merge. PCL, OpenCV and Ceres stay in the .cc files; the headers take plain data.
hair_library(fusion
  SOURCES background.cc fuse.cc icp.cc pose_graph.cc station_cloud.cc
  PUBLIC_LINK hair::core hair::geometry hair::codec
  PRIVATE_LINK ${PCL_LIBRARIES} opencv_core opencv_imgproc opencv_objdetect Ceres::ceres)
target_include_directories(hair_fusion SYSTEM PRIVATE ${PCL_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(hair_fusion PRIVATE ${PCL_DEFINITIONS})
