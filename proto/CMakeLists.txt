# Every message on the wire and in the session manifest, built into one library.
set(HAIR_PROTO_FILES
  hair/v1/common.proto
  hair/v1/station.proto
  hair/v1/capture.proto
  hair/v1/clock.proto
  hair/v1/operator.proto
  hair/v1/manifest.proto
  hair/v1/envelope.proto)
add_library(hair_proto ${HAIR_PROTO_FILES})
add_library(hair::proto ALIAS hair_proto)
protobuf_generate(TARGET hair_proto LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
target_include_directories(hair_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(hair_proto PUBLIC protobuf::libprotobuf)
