hair_library(codec
  SOURCES image_codec.cc depth_codec.cc jpeg_region.cc
  PUBLIC_LINK hair::core
  PRIVATE_LINK hair::opencv PkgConfig::ZSTD JPEG::JPEG)
if(HAIR_FUZZ_ONLY)
  # libFuzzer's convention: the depth codec's checksums, which would stop every mutation, are skipped.
  target_compile_definitions(hair_codec PRIVATE FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION)
endif()
