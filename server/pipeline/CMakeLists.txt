# Batch stages' I/O around the pure algorithm folders.
hair_library(pipeline
  SOURCES calibration_inputs.cc fuse_session.cc strand_session.cc reconstruct.cc reconstruct_events.cc reconstruct_stages.cc stage_cache.cc
  PUBLIC_LINK hair::calib hair::fusion hair::strands hair::io nlohmann_json::nlohmann_json
  PRIVATE_LINK hair::codec hair::export)
