hair_library(export
  SOURCES contact_sheet.cc point_cloud_file.cc overlay.cc report_images.cc report_html.cc
  PUBLIC_LINK hair::core hair::io hair::strands
  PRIVATE_LINK hair::opencv hair::pcl OpenSSL::Crypto)
