find_package(cppzmq REQUIRED)
hair_library(net
  SOURCES clock_sync.cc wire.cc
  PUBLIC_LINK hair::core hair::proto cppzmq)
