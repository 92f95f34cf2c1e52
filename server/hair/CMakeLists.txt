# The strand pipeline (thesis ch. 4, §5.1): splines, connection analysis, smoothing, the multi-view
# merge. Pure: plain data in and out.
hair_library(strands
  SOURCES spline.cc connection.cc smoothing.cc merge.cc
  PUBLIC_LINK hair::core hair::geometry)
