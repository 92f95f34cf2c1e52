hair_library(eval
  SOURCES calibration_error.cc dslr_mapping.cc surface_distance.cc strand_metrics.cc
  PUBLIC_LINK hair::core hair::io hair::geometry
  PRIVATE_LINK ${PCL_LIBRARIES})
target_include_directories(hair_eval SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(hair_eval PRIVATE ${PCL_DEFINITIONS})
