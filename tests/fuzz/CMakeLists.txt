# libFuzzer targets, one per parser of outside input (README: Testing > Fuzzing).
# The main (g++) build configures a second build of this source tree with clang++-14 and
# HAIR_FUZZ_ONLY, which builds only the parser libraries and these targets under ASan and UBSan,
# and adds one ctest test per target (label `fuzz`) that runs it for 30 s over its seed corpus
# and its regression inputs.
set(HAIR_FUZZ_TARGETS wire node_handlers server_handlers depth_codec session rig_yaml annotations strands clouds jpeg)

if(HAIR_FUZZ_ONLY)
  # hair_fuzzer(NAME [SOURCES ...] LINK ...): tests/fuzz/NAME_fuzz.cc as the NAME_fuzz program.
  function(hair_fuzzer name)
    cmake_parse_arguments(ARG "" "" "SOURCES;LINK" ${ARGN})
    add_executable(${name}_fuzz ${name}_fuzz.cc ${ARG_SOURCES})
    target_include_directories(${name}_fuzz PRIVATE ${PROJECT_SOURCE_DIR})
    target_link_libraries(${name}_fuzz PRIVATE ${ARG_LINK})
    target_link_options(${name}_fuzz PRIVATE -fsanitize=fuzzer)
    hair_target_defaults(${name}_fuzz)
  endfunction()
  hair_fuzzer(wire LINK hair::net hair::codec hair::proto)
  # The station's handlers behind its wire (node/station_actor.h), with a capture job's path.
  hair_fuzzer(node_handlers LINK hair::node_station hair::net spdlog::spdlog)
  # The server's handlers behind its wire (server/service/capture_server.h), with the session writer.
  hair_fuzzer(server_handlers LINK hair::service hair::net hair::io hair::proto spdlog::spdlog)
  hair_fuzzer(depth_codec LINK hair::codec)
  hair_fuzzer(session LINK hair::io)
  hair_fuzzer(rig_yaml LINK hair::io)
  hair_fuzzer(annotations LINK hair::io)
  hair_fuzzer(strands LINK hair::io)
  # The PCD reader is server/export's one PCL file; the export library itself needs the strand pipeline.
  hair_fuzzer(clouds SOURCES ${PROJECT_SOURCE_DIR}/server/export/point_cloud_file.cc LINK hair::io hair::pcl)
  # The node's marker walk (node/devices/jpeg_info.cc) and common/codec's region decoder.
  hair_fuzzer(jpeg SOURCES ${PROJECT_SOURCE_DIR}/node/devices/jpeg_info.cc LINK hair::codec)
  # Writes the seed corpora (tests/fuzz/corpus) from real data and real encoders.
  add_executable(fuzz_corpus make_corpus.cc ${PROJECT_SOURCE_DIR}/node/devices/jpeg_info.cc)
  target_link_libraries(fuzz_corpus PRIVATE hair::net hair::codec hair::proto hair::io hair::opencv)
  hair_target_defaults(fuzz_corpus)
  return()
endif()

# The main build: find clang++-14 with libFuzzer and the sanitizers, then build and test.
set(HAIR_FUZZ_MISSING "")
find_program(HAIR_FUZZ_CXX clang++-14)
find_program(HAIR_FUZZ_CC clang-14)
if(NOT HAIR_FUZZ_CXX OR NOT HAIR_FUZZ_CC)
  set(HAIR_FUZZ_MISSING "clang-14 and clang++-14 are not installed (Debian packages clang-14, libclang-rt-14-dev, libfuzzer-14-dev)")
else()
  set(probe_dir ${CMAKE_CURRENT_BINARY_DIR}/probe)
  file(WRITE ${probe_dir}/probe.cc
    "#include <cstddef>\n#include <cstdint>\nextern \"C\" int LLVMFuzzerTestOneInput(const uint8_t*, size_t) { return 0; }\n")
  execute_process(COMMAND ${HAIR_FUZZ_CXX} -fsanitize=fuzzer,address,undefined ${probe_dir}/probe.cc -o ${probe_dir}/probe
    RESULT_VARIABLE probe_rc OUTPUT_VARIABLE probe_out ERROR_VARIABLE probe_out)
  if(NOT probe_rc EQUAL 0)
    set(HAIR_FUZZ_MISSING "clang++-14 cannot link -fsanitize=fuzzer,address,undefined (Debian packages libclang-rt-14-dev, libfuzzer-14-dev): ${probe_out}")
  endif()
endif()

if(HAIR_FUZZ_MISSING)
  message(WARNING "fuzz tests: ${HAIR_FUZZ_MISSING}; the fuzz_toolchain test fails until they are installed (deploy/install-deps.sh)")
  add_test(NAME fuzz_toolchain COMMAND sh -c "echo \"fuzz targets not built: $0\" >&2; exit 1" "${HAIR_FUZZ_MISSING}")
  set_tests_properties(fuzz_toolchain PROPERTIES LABELS fuzz)
  return()
endif()

include(ExternalProject)
set(HAIR_FUZZ_BINARY_DIR ${PROJECT_BINARY_DIR}/fuzz)
set(fuzz_byproducts)
foreach(t IN LISTS HAIR_FUZZ_TARGETS)
  list(APPEND fuzz_byproducts ${HAIR_FUZZ_BINARY_DIR}/tests/fuzz/${t}_fuzz)
endforeach()
ExternalProject_Add(hair_fuzzers
  SOURCE_DIR ${PROJECT_SOURCE_DIR}
  BINARY_DIR ${HAIR_FUZZ_BINARY_DIR}
  CMAKE_GENERATOR Ninja
  CMAKE_ARGS -DCMAKE_CXX_COMPILER=${HAIR_FUZZ_CXX} -DCMAKE_C_COMPILER=${HAIR_FUZZ_CC} -DCMAKE_BUILD_TYPE=RelWithDebInfo
             -DHAIR_FUZZ_ONLY=ON -DHAIR_BUILD_TESTS=OFF -DHAIR_BUILD_BENCHMARKS=OFF
  BUILD_ALWAYS ON
  BUILD_BYPRODUCTS ${fuzz_byproducts}
  INSTALL_COMMAND "")

foreach(t IN LISTS HAIR_FUZZ_TARGETS)
  add_test(NAME fuzz_${t}
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.sh ${HAIR_FUZZ_BINARY_DIR}/tests/fuzz/${t}_fuzz
            ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t} 30 ${HAIR_FUZZ_BINARY_DIR}/artifacts/${t})
  set_tests_properties(fuzz_${t} PROPERTIES LABELS fuzz TIMEOUT 300)
endforeach()
