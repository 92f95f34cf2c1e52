hair_library(service SOURCES capture_server.cc
  PUBLIC_LINK hair::net
  PRIVATE_LINK hair::io hair::codec hair::pipeline hair::calib spdlog::spdlog)
