hair_library(codec
  SOURCES image_codec.cc depth_codec.cc jpeg_region.cc
  PUBLIC_LINK hair::core
  PRIVATE_LINK hair::opencv PkgConfig::ZSTD JPEG::JPEG)
