# Every external dependency of hair-rig, found in one place (included from the top-level
# CMakeLists.txt), and the helper targets that carry their include folders, definitions and
# libraries. Folders link targets (hair::opencv, hair::pcl, PkgConfig::..., Ceres::ceres) and
# never name *_INCLUDE_DIRS themselves. deploy/install-deps.sh installs them all on Debian.

find_package(Threads REQUIRED)
find_package(Protobuf REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d objdetect ximgproc)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(PCL 1.12 REQUIRED COMPONENTS common io kdtree search filters features)
find_package(OpenSSL REQUIRED)
find_package(Ceres 2 REQUIRED)
find_package(nanoflann REQUIRED)
find_package(JPEG REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(cppzmq REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OPENNI2 REQUIRED IMPORTED_TARGET libopenni2)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
pkg_check_modules(GPHOTO2 REQUIRED IMPORTED_TARGET libgphoto2)

# OpenNI2's driver repository, where the simulated-station plugin is installed: the Drivers
# folder beside the real libOpenNI2.so.
find_library(HAIR_OPENNI2_LIBRARY NAMES OpenNI2 HINTS ${OPENNI2_LIBRARY_DIRS} REQUIRED)
get_filename_component(HAIR_OPENNI2_REAL "${HAIR_OPENNI2_LIBRARY}" REALPATH)
get_filename_component(HAIR_OPENNI2_LIBDIR "${HAIR_OPENNI2_REAL}" DIRECTORY)
set(HAIR_OPENNI2_DRIVER_DIR "${HAIR_OPENNI2_LIBDIR}/OpenNI2/Drivers" CACHE PATH "OpenNI2 driver repository for the simulated-station plugin")

if(HAIR_BUILD_TESTS)
  find_package(GTest REQUIRED)
  if(HAIR_BUILD_BENCHMARKS)
    find_package(benchmark REQUIRED)
    # The ICP benchmark's peer (tests/bench/icp); left out where libopen3d-dev is missing.
    find_package(Open3D QUIET)
  endif()
endif()

# hair::opencv: the OpenCV modules above, with their headers as system includes.
add_library(hair_opencv INTERFACE)
add_library(hair::opencv ALIAS hair_opencv)
target_include_directories(hair_opencv SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(hair_opencv INTERFACE ${OpenCV_LIBS})

# hair::pcl: the PCL components above with their headers, definitions and third-party libraries.
set(HAIR_PCL_DEFINITIONS)
set(HAIR_PCL_OPTIONS)
foreach(flag IN LISTS PCL_DEFINITIONS)
  if(flag MATCHES "^-D")
    list(APPEND HAIR_PCL_DEFINITIONS "${flag}")
  elseif(NOT flag STREQUAL "")
    list(APPEND HAIR_PCL_OPTIONS "${flag}")
  endif()
endforeach()
add_library(hair_pcl INTERFACE)
add_library(hair::pcl ALIAS hair_pcl)
target_include_directories(hair_pcl SYSTEM INTERFACE ${PCL_INCLUDE_DIRS})
target_compile_definitions(hair_pcl INTERFACE ${HAIR_PCL_DEFINITIONS})
target_compile_options(hair_pcl INTERFACE ${HAIR_PCL_OPTIONS})
target_link_libraries(hair_pcl INTERFACE ${PCL_LIBRARIES})
