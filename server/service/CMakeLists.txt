# The capture service: the station and operator handlers, the session writer and the job runner.
# It builds without the calibration (PCL, Ceres), so the fuzz build takes it too (server_handlers_fuzz).
hair_library(service SOURCES capture_server.cc station_registry.cc capture_coordinator.cc capture_session.cc operator_api.cc local_operator.cc preview_store.cc job_runner.cc reconstruct_job.cc
  PUBLIC_LINK hair::net hair::io
  PRIVATE_LINK hair::codec hair::geometry hair::pipeline_events spdlog::spdlog)
hair_library(operator_client SOURCES operator_client.cc operator_json.cc
  PUBLIC_LINK hair::net nlohmann_json::nlohmann_json)
if(HAIR_FUZZ_ONLY)
  return()
endif()
# The work of calibrate jobs (rig_calibration_job.h).
hair_library(service_calib SOURCES rig_calibration_job.cc
  PUBLIC_LINK hair::service
  PRIVATE_LINK hair::pipeline hair::calib)
