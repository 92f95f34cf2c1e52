# Batch stages' I/O around the pure algorithm folders.
hair_library(pipeline
  SOURCES calibration_inputs.cc fuse_session.cc strand_session.cc truth_scores.cc accuracy_session.cc report_session.cc
  PUBLIC_LINK hair::calib hair::fusion hair::strands hair::io hair::eval nlohmann_json::nlohmann_json
  PRIVATE_LINK hair::codec hair::export)
