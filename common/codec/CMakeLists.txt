hair_library(codec
  SOURCES image_codec.cc depth_codec.cc jpeg_region.cc
  PUBLIC_LINK hair::core
  PRIVATE_LINK opencv_core opencv_imgcodecs opencv_imgproc PkgConfig::ZSTD JPEG::JPEG)
target_include_directories(hair_codec SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
