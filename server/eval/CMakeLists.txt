hair_library(eval
  SOURCES calibration_error.cc dslr_mapping.cc surface_distance.cc strand_metrics.cc strand2d_metrics.cc realism.cc mask_metrics.cc skull_error.cc
    connection_accuracy.cc visible_strands.cc annotation_synth.cc root_metrics.cc
  PUBLIC_LINK hair::core hair::geometry hair::io
  PRIVATE_LINK hair::opencv hair::calib)
