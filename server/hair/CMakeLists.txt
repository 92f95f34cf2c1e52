# The strand pipeline (thesis ch. 4): segmentation, skull, 2D strands, lifting, connection
# analysis, smoothing, merge. OpenCV, PCL and Ceres stay in the .cc files.
hair_library(strands
  SOURCES lifting.cc skull.cc
  PUBLIC_LINK hair::core hair::geometry
  PRIVATE_LINK Ceres::ceres)
