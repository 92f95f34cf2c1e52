# The strand pipeline (thesis ch. 4): segmentation, skull, 2D strands, lifting, connection
# analysis, smoothing, merge. OpenCV stays in the .cc files; the headers take plain data.
hair_library(strands
  SOURCES segmentation.cc
  PUBLIC_LINK hair::core hair::geometry
  PRIVATE_LINK hair::opencv)
