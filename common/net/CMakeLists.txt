hair_library(net
  SOURCES clock_sync.cc wire.cc curve.cc convert.cc
  PUBLIC_LINK hair::core hair::proto cppzmq
  PRIVATE_LINK nlohmann_json::nlohmann_json)
