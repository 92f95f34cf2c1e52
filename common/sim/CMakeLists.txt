include(GNUInstallDirs)
hair_library(sim
  SOURCES rig.cc head.cc hair_growth.cc board.cc raster.cc strand_raster.cc hair_shading.cc shadow_map.cc sensors.cc simulator.cc sim_session.cc sim_world.cc
          studio.cc body.cc scene.cc
  PUBLIC_LINK hair::core hair::geometry
  PRIVATE_LINK hair::codec hair::opencv Threads::Threads nlohmann_json::nlohmann_json)
target_link_libraries(hair_sim PUBLIC hair::io)
# The person scene's default head (scene.h, DefaultHeadMeshPath): the installed copy, else the source tree's.
set(HAIR_HEAD_DIR "${PROJECT_SOURCE_DIR}/tests/data/head")
target_compile_definitions(hair_sim PRIVATE
  HAIR_SOURCE_HEAD_MESH="${HAIR_HEAD_DIR}/generic_neutral_mesh.obj"
  HAIR_INSTALLED_HEAD_MESH="${CMAKE_INSTALL_FULL_DATADIR}/hair-rig/head/generic_neutral_mesh.obj")
install(FILES "${HAIR_HEAD_DIR}/generic_neutral_mesh.obj" "${HAIR_HEAD_DIR}/LICENSE" "${HAIR_HEAD_DIR}/SOURCE.md"
  DESTINATION "${CMAKE_INSTALL_DATADIR}/hair-rig/head" COMPONENT openni2-driver)
