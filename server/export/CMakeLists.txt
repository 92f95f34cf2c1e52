hair_library(export
  SOURCES contact_sheet.cc point_cloud_file.cc overlay.cc strand_obj.cc blender_scene.cc render_images.cc report_images.cc report_html.cc
  PUBLIC_LINK hair::core hair::io hair::strands
  PRIVATE_LINK hair::opencv hair::pcl nlohmann_json::nlohmann_json OpenSSL::Crypto)
install(FILES blender/hair_scene.py DESTINATION share/hair-rig/blender)
