hair_library(export
  SOURCES contact_sheet.cc point_cloud_file.cc
  PUBLIC_LINK hair::core hair::io
  PRIVATE_LINK opencv_core opencv_imgproc opencv_imgcodecs ${PCL_LIBRARIES})
target_include_directories(hair_export SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS} ${PCL_INCLUDE_DIRS})
target_compile_definitions(hair_export PRIVATE ${PCL_DEFINITIONS})
