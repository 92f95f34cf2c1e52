# hair-node: devices (OpenNI2, gphoto2 and V4L2), the OpenNI2 driver plugin for
# simulated stations, and (with the capture network) the station loop and main.
hair_library(node_sim_uri SOURCES openni2_driver/sim_uri.cc PUBLIC_LINK hair::core)
hair_library(node_sim SOURCES openni2_driver/sim_station.cc PUBLIC_LINK hair::node_sim_uri hair::sim)
hair_library(node_core SOURCES frame_ring.cc node_clock.cc PUBLIC_LINK hair::core)

if(NOT HAIR_FUZZ_ONLY)  # the fuzz build needs the libraries only
# The plugin OpenNI2 loads from its driver repository. `cmake --install build --component
# openni2-driver` puts it there, with the person scene's default head mesh (common/sim), so that
# the installed driver does not depend on this source tree (deploy/build.sh does this).
add_library(HairSimDriver MODULE openni2_driver/hair_sim_driver.cc)
target_link_libraries(HairSimDriver PRIVATE hair::node_sim PkgConfig::OPENNI2)
target_compile_options(HairSimDriver PRIVATE -Wall -Wextra -Wno-unused-parameter)
# Debian's OpenNI2 loads the drivers named lib*.so.0 in its repository.
set_target_properties(HairSimDriver PROPERTIES SUFFIX ".so.0")
install(TARGETS HairSimDriver LIBRARY DESTINATION "${HAIR_OPENNI2_DRIVER_DIR}" COMPONENT openni2-driver)
endif()

hair_library(node_devices SOURCES devices/openni2_camera.cc devices/usb_devices.cc
  devices/jpeg_info.cc devices/gphoto2_camera.cc devices/v4l2_camera.cc
  PUBLIC_LINK hair::core
  PRIVATE_LINK PkgConfig::OPENNI2 PkgConfig::LIBUSB PkgConfig::GPHOTO2 hair::opencv)

# The simulated station's DSLR, a still camera like the real ones.
hair_library(node_sim_dslr SOURCES devices/sim_dslr.cc PUBLIC_LINK hair::node_sim PRIVATE_LINK spdlog::spdlog)

# The station: camera thread, capture job, station actor, and RunStation that wires them.
hair_library(node_station SOURCES camera_thread.cc capture_job.cc station_actor.cc station.cc
  PUBLIC_LINK hair::net hair::node_core hair::node_devices
  PRIVATE_LINK hair::node_sim_dslr hair::node_sim hair::codec hair::geometry spdlog::spdlog)
if(NOT HAIR_FUZZ_ONLY)
  hair_tool(hair-node SOURCES hair_node_main.cc LINK hair::node_station CLI11::CLI11 spdlog::spdlog)
  install(TARGETS hair-node RUNTIME DESTINATION bin)
endif()
