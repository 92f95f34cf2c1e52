# Batch stages' I/O around the pure algorithm folders.
hair_library(pipeline
  SOURCES calibration_inputs.cc
  PUBLIC_LINK hair::calib hair::io
  PRIVATE_LINK hair::codec)
