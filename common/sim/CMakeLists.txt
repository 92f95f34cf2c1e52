hair_library(sim
  SOURCES rig.cc head.cc hair_growth.cc board.cc raster.cc hair_shading.cc shadow_map.cc sensors.cc simulator.cc sim_session.cc sim_world.cc
  PUBLIC_LINK hair::core hair::geometry
  PRIVATE_LINK hair::codec hair::opencv Threads::Threads nlohmann_json::nlohmann_json)
target_link_libraries(hair_sim PUBLIC hair::io)
