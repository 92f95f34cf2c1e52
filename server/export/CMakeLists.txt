hair_library(export
  SOURCES contact_sheet.cc
  PUBLIC_LINK hair::core hair::io
  PRIVATE_LINK opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(hair_export SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
