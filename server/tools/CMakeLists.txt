# The tools' one way of printing JSON and failures.
hair_library(tool_output
  SOURCES tool_output.cc
  PUBLIC_LINK hair::core nlohmann_json::nlohmann_json)
hair_tool(hair-sim SOURCES hair_sim_main.cc
  LINK hair::sim hair::export hair::tool_output CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)
hair_tool(hair-eval SOURCES hair_eval_main.cc hair_eval_rig.cc hair_eval_photos.cc
  LINK hair::eval hair::pipeline hair::calib hair::io hair::tool_output CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)
hair_tool(hair-session SOURCES hair_session_main.cc
  LINK hair::io hair::tool_output CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)
install(TARGETS hair-sim hair-eval hair-session RUNTIME DESTINATION bin)
hair_tool(hair-server SOURCES hair_server_main.cc LINK hair::service hair::service_calib hair::web CLI11::CLI11 spdlog::spdlog)
hair_tool(hairctl SOURCES hairctl_main.cc LINK hair::operator_client hair::tool_output CLI11::CLI11 nlohmann_json::nlohmann_json)
install(TARGETS hair-server hairctl RUNTIME DESTINATION bin)
hair_tool(hair-keys SOURCES hair_keys_main.cc LINK hair::net hair::io OpenSSL::Crypto CLI11::CLI11)
install(TARGETS hair-keys RUNTIME DESTINATION bin)
hair_tool(hair-calibrate SOURCES hair_calibrate_main.cc LINK hair::pipeline hair::calib hair::io hair::tool_output CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)
install(TARGETS hair-calibrate RUNTIME DESTINATION bin)
hair_tool(hair-fuse SOURCES hair_fuse_main.cc LINK hair::pipeline hair::fusion hair::export hair::io hair::tool_output CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)
install(TARGETS hair-fuse RUNTIME DESTINATION bin)
hair_tool(hair-strands SOURCES hair_strands_main.cc
  LINK hair::strands hair::pipeline hair::export hair::codec hair::io hair::tool_output CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)
install(TARGETS hair-strands RUNTIME DESTINATION bin)
hair_tool(hair-reconstruct SOURCES hair_reconstruct_main.cc LINK hair::pipeline hair::core CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)
install(TARGETS hair-reconstruct RUNTIME DESTINATION bin)
hair_tool(hair-report SOURCES hair_report_main.cc LINK hair::pipeline hair::tool_output CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)
install(TARGETS hair-report RUNTIME DESTINATION bin)
