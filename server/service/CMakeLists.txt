hair_library(service SOURCES capture_server.cc station_registry.cc capture_coordinator.cc capture_session.cc operator_api.cc local_operator.cc preview_store.cc job_runner.cc reconstruct_job.cc
  PUBLIC_LINK hair::net hair::io
  PRIVATE_LINK hair::codec hair::pipeline hair::calib spdlog::spdlog)
hair_library(operator_client SOURCES operator_client.cc operator_json.cc
  PUBLIC_LINK hair::net nlohmann_json::nlohmann_json)
