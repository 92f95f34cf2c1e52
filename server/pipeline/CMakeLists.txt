# hair-reconstruct's progress protocol, which the service's job runner reads: its own library, so
# that the service builds without the pipeline (and the fuzz build takes it).
hair_library(pipeline_events SOURCES reconstruct_events.cc PUBLIC_LINK hair::core nlohmann_json::nlohmann_json)
if(HAIR_FUZZ_ONLY)
  return()
endif()

# Batch stages' I/O around the pure algorithm folders, and the batch controller.
hair_library(pipeline
  SOURCES calibration_inputs.cc fuse_session.cc strand_session.cc export_session.cc truth_scores.cc accuracy_session.cc report_session.cc
          reconstruct.cc reconstruct_stages.cc stage_cache.cc
  PUBLIC_LINK hair::pipeline_events hair::calib hair::fusion hair::strands hair::io hair::eval nlohmann_json::nlohmann_json
  PRIVATE_LINK hair::codec hair::export)
# The Blender script in the source tree, found when the installed one is not (FindBlenderScript).
target_compile_definitions(hair_pipeline PRIVATE HAIR_BLENDER_SCRIPT_SOURCE="${PROJECT_SOURCE_DIR}/server/export/blender/hair_scene.py")
