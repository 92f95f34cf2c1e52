hair_library(export
  SOURCES contact_sheet.cc point_cloud_file.cc
  PUBLIC_LINK hair::core hair::io
  PRIVATE_LINK hair::opencv hair::pcl)
