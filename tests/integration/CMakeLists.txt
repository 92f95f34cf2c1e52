hair_test(tools_integration_test SOURCES tools_test.cc LINK hair::io nlohmann_json::nlohmann_json LABELS integration)
add_dependencies(tools_integration_test hair-sim hair-eval hair-session)
hair_test(tools_realdata_test SOURCES tools_realdata_test.cc LINK hair::io nlohmann_json::nlohmann_json LABELS realdata)  # real processes too; one label, as ctest labels from gtest discovery take one
add_dependencies(tools_realdata_test hair-sim hair-eval hair-session)
hair_test(openni2_sim_test SOURCES openni2_sim_test.cc LINK hair::node_devices PkgConfig::OPENNI2 LABELS integration)
add_dependencies(openni2_sim_test HairSimDriver)
hair_test(capture_network_test SOURCES capture_network_test.cc LINK hair::io nlohmann_json::nlohmann_json LABELS integration SERIAL)
add_dependencies(capture_network_test hair-server hair-node hairctl hair-keys HairSimDriver)
