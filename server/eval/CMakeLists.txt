hair_library(eval
  SOURCES calibration_error.cc dslr_mapping.cc surface_distance.cc strand_metrics.cc realism.cc connection_accuracy.cc
  PUBLIC_LINK hair::core hair::geometry
  PRIVATE_LINK hair::opencv)
