hair_library(geometry
  SOURCES camera.cc depth.cc nearest_points.cc ellipsoid.cc
  PUBLIC_LINK hair::core
  PRIVATE_LINK nanoflann::nanoflann)
