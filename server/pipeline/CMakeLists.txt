# Batch stages' I/O around the pure algorithm folders.
hair_library(pipeline
  SOURCES calibration_inputs.cc fuse_session.cc strand_session.cc
  PUBLIC_LINK hair::calib hair::fusion hair::strands hair::io
  PRIVATE_LINK hair::codec hair::export nlohmann_json::nlohmann_json)
