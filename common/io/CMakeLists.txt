hair_library(io
  SOURCES file_util.cc session_store.cc session_reader.cc rig_calibration.cc ply.cc hair_format.cc strands_json.cc obj_mesh.cc strand_annotations.cc strand_visibility.cc
  PUBLIC_LINK hair::core hair::codec
  PRIVATE_LINK OpenSSL::Crypto nlohmann_json::nlohmann_json hair::opencv)
