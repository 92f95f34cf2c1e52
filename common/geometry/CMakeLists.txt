hair_library(geometry
  SOURCES camera.cc depth.cc
  PUBLIC_LINK hair::core)
