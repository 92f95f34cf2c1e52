# Batch stages' I/O around the pure algorithm folders.
hair_library(pipeline
  SOURCES calibration_inputs.cc fuse_session.cc
  PUBLIC_LINK hair::calib hair::fusion hair::io
  PRIVATE_LINK hair::codec nlohmann_json::nlohmann_json)
