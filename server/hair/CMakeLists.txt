# The strand pipeline (thesis ch. 4, issue 13): segmentation, skull, 2D strands, lifting,
# connection analysis, smoothing and merge. OpenCV and Ceres stay in the .cc files; the headers
# take plain data.
hair_library(strands
  SOURCES segmentation.cc orientation.cc trace2d.cc lifting.cc skull.cc
  PUBLIC_LINK hair::core hair::geometry
  PRIVATE_LINK hair::opencv Ceres::ceres)
