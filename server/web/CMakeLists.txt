# The operator web console of hair-server: the HTTP layer (Debian's cpp-httplib) and the
# console's static files (console/), installed to share/hair-rig/web.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
hair_library(web SOURCES web_console.cc
  PUBLIC_LINK hair::operator_client hair::core
  PRIVATE_LINK PkgConfig::HTTPLIB hair::io hair::opencv OpenSSL::Crypto spdlog::spdlog nlohmann_json::nlohmann_json)
target_compile_definitions(hair_web PRIVATE HAIR_WEB_SOURCE_ROOT="${CMAKE_CURRENT_SOURCE_DIR}/console")
install(DIRECTORY console/ DESTINATION share/hair-rig/web)
