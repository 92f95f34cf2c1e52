# The strand pipeline (thesis ch. 4, §5.1, issue 13): segmentation, skull, 2D strands, lifting,
# splines and connection analysis, smoothing and the multi-view merge. OpenCV and Ceres stay in
# the .cc files; the headers take plain data.
hair_library(strands
  SOURCES segmentation.cc segmentation_thesis.cc segmentation_internal.cc segmentation_priors.cc orientation.cc trace2d.cc hair_points.cc lifting.cc skull.cc spline.cc connection.cc smoothing.cc merge.cc roots.cc
  PUBLIC_LINK hair::core hair::geometry
  PRIVATE_LINK hair::vision hair::opencv Ceres::ceres)
