cmake_minimum_required(VERSION 3.22)
project(hair-rig VERSION 0.1.0 LANGUAGES C CXX)

option(HAIR_BUILD_TESTS "Build the unit and integration tests" ON)
option(HAIR_BUILD_BENCHMARKS "Build the benchmarks" ON)
# The clang build tests/fuzz starts: only the parser libraries and their libFuzzer targets,
# under ASan and UBSan.
option(HAIR_FUZZ_ONLY "Build only the parsers of outside input and their fuzz targets" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(HairTarget)
include(HairSanitize)

include(HairDependencies)

set(HAIR_VERSION ${PROJECT_VERSION})

if(HAIR_FUZZ_ONLY)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fsanitize=fuzzer-no-link)
  add_link_options(-fsanitize=address,undefined)
  add_subdirectory(proto)
  add_subdirectory(common/core)
  add_subdirectory(common/codec)
  add_subdirectory(common/net)
  add_subdirectory(common/io)
  # The node's libraries, for the station's message handlers (node_handlers_fuzz).
  add_subdirectory(common/geometry)
  add_subdirectory(common/sim)
  add_subdirectory(node)
  # The server's capture service, for its message handlers (server_handlers_fuzz); its
  # folders build only that library (and hair-reconstruct's event protocol) here.
  add_subdirectory(server/pipeline)
  add_subdirectory(server/service)
  add_subdirectory(tests/fuzz)
  return()
endif()

add_subdirectory(proto)
add_subdirectory(common)
add_subdirectory(server)
add_subdirectory(node)
if(HAIR_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
