hair_library(net
  SOURCES clock_sync.cc wire.cc curve.cc convert.cc messages.cc
  PUBLIC_LINK hair::core cppzmq
  PRIVATE_LINK hair::proto
  nlohmann_json::nlohmann_json)
