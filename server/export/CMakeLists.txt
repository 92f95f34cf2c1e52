hair_library(export
  SOURCES contact_sheet.cc point_cloud_file.cc overlay.cc
  PUBLIC_LINK hair::core hair::io hair::strands
  PRIVATE_LINK hair::opencv hair::pcl)
