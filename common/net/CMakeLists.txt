# ZeroMQ sockets, the proto envelope and CURVE keys join this library with the capture network.
hair_library(net
  SOURCES clock_sync.cc
  PUBLIC_LINK hair::core)
