# Fusion (thesis §3.2, §3.3.2): station clouds, background removal, point-to-plane ICP, the pose
# graph and the merge. PCL, OpenCV and Ceres stay in the .cc files; the headers take plain data.
hair_library(fusion
  SOURCES background.cc fuse.cc global_registration.cc icp.cc joint_icp.cc pose_graph.cc station_cloud.cc
  PUBLIC_LINK hair::core hair::geometry hair::codec
  PRIVATE_LINK hair::vision hair::pcl hair::opencv Ceres::ceres)
