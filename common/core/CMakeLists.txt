hair_library(core
  SOURCES status.cc rigid_transform.cc logging.cc clock.cc summary.cc rig_calibration.cc pose6.cc
  PUBLIC_LINK Eigen3::Eigen
  PRIVATE_LINK spdlog::spdlog)
target_compile_definitions(hair_core PUBLIC HAIR_VERSION="${HAIR_VERSION}")
