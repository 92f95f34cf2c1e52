include(GoogleTest)

# Real third-party data: the files whose licence allows it ship in tests/data (found through
# HAIR_SOURCE_DIR); the rest stay in ../shared/data. HAIR_TEST_DATA, when set, is searched first.
set(HAIR_DEFAULT_TEST_DATA "${PROJECT_SOURCE_DIR}/../shared/data")

# hair_test(NAME SOURCES ... LINK ... LABELS ... [SERIAL] [FULL_LEAK_STACKS | SMALL_QUARANTINE])
# FULL_LEAK_STACKS: under ASan, record whole malloc stacks (the slow unwinder) for these tests, so
# a leak made inside a library that is unloaded before the leak check still shows the callers
# that tests/sanitizers/lsan.supp names.
# SMALL_QUARANTINE: under ASan, hold at most 8 MB of freed memory (quarantine_size_mb; ASan's
# default is 256 MB) in these tests and the programs they run, for tests that bound a process's
# resident memory: the soak's server passes each capture's frames through and frees them, and
# the default quarantine alone grew it by 49 MB in a minute.
function(hair_test name)
  cmake_parse_arguments(ARG "SERIAL;FULL_LEAK_STACKS;SMALL_QUARANTINE" "" "SOURCES;LINK;LABELS" ${ARGN})
  if(ARG_FULL_LEAK_STACKS AND ARG_SMALL_QUARANTINE)
    message(FATAL_ERROR "hair_test(${name}): FULL_LEAK_STACKS and SMALL_QUARANTINE are not made to go together")
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LINK} hair_test_support GTest::gtest GTest::gtest_main GTest::gmock)
  hair_target_defaults(${name})
  set(extra)
  if(ARG_SERIAL)
    list(APPEND extra RUN_SERIAL TRUE)
  endif()
  if(ARG_FULL_LEAK_STACKS AND HAIR_SANITIZE STREQUAL "address")
    # path_list_append: after a ':', as sanitizer options are separated.
    list(APPEND extra ENVIRONMENT_MODIFICATION "LSAN_OPTIONS=path_list_append:fast_unwind_on_malloc=0")
  endif()
  if(ARG_SMALL_QUARANTINE AND HAIR_SANITIZE STREQUAL "address")
    list(APPEND extra ENVIRONMENT_MODIFICATION "ASAN_OPTIONS=path_list_append:quarantine_size_mb=8")
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS "${ARG_LABELS}" ${extra} DISCOVERY_TIMEOUT 60)
endfunction()

add_library(hair_test_support STATIC support/test_data.cc)
target_include_directories(hair_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(hair_test_support PRIVATE HAIR_DEFAULT_TEST_DATA="${HAIR_DEFAULT_TEST_DATA}"
  HAIR_SOURCE_DIR="${PROJECT_SOURCE_DIR}" HAIR_BINARY_DIR="${PROJECT_BINARY_DIR}")
target_link_libraries(hair_test_support PUBLIC hair::core)
# Real scans for registration tests and icp_bench: a Kinect depth frame, split halves, the bunny's truth.
add_library(hair_test_scans STATIC support/split_scan.cc)
target_include_directories(hair_test_scans PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hair_test_scans PUBLIC hair::core PRIVATE hair::opencv)
hair_target_defaults(hair_test_scans)

add_subdirectory(unit)
add_subdirectory(integration)
add_subdirectory(hardware)
add_subdirectory(browser)
# The fuzzers have their own ASan build; a sanitizer build of the tree leaves them out.
if(NOT HAIR_SANITIZE)
  add_subdirectory(fuzz)
endif()
if(HAIR_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
