// Background removal before fusion (thesis §3.2.1): the face-tracking depth box of the front
// view shared by every view, and the calibrated capture volume for rigs where no face is found.
#pragma once

#include <Eigen/Core>
#include <string>

#include "common/core/rig_calibration.h"
#include "common/core/status.h"
#include "common/core/types.h"
#include "common/geometry/depth.h"

namespace hair::fusion {

struct FaceBoxOptions {
  // The box keeps depths from (mean face depth - near_m) to (mean face depth + far_m), metres
  // (the thesis's -15 / +30 cm).
  double near_m = 0.15;
  double far_m = 0.30;
  // OpenCV cascade parameters: pyramid step (> 1), neighbours a detection needs (>= 1), and the
  // smallest face, pixels of the Kinect RGB image.
  double scale_factor = 1.1;
  int min_neighbours = 4;
  int min_face_px = 30;
  // The depth is averaged over this central share of the face rectangle, (0, 1].
  double core_fraction = 0.5;
  // A detection is a face only if it is a face's size where its depth puts it, metres, and its
  // core stands off its own plane by at least min_relief_m RMS (a nose and eye sockets; the
  // flat patch of floor or wall a cascade sometimes fires on does not).
  double min_face_width_m = 0.10;
  double max_face_width_m = 0.30;
  double min_relief_m = 0.004;
  Status Validate() const;
};

struct FaceBox {
  bool found = false;
  std::string message;                      // why no face box, when not found
  int x = 0, y = 0, width = 0, height = 0;  // the face in the front view's Kinect RGB
  size_t face_points = 0;                   // depth points averaged
  double mean_depth_m = 0;
  double width_m = 0;                // the rectangle's width at the mean depth
  double relief_m = 0;               // RMS of the core's points from their plane
  int detections = 0;                // what the cascade returned, faces or not
  double near_z_m = 0, far_z_m = 0;  // the depth range every view keeps
};

// Runs the cascade (the XML text of an OpenCV cascade, e.g. Debian opencv-data's
// haarcascade_frontalface_default.xml) on the front view's Kinect RGB, takes the largest
// detection that is a face by its size and relief (FaceBoxOptions), and the mean depth of the
// points that register inside its core. A cascade that does not parse is an error; no face is
// a box that is not found, whose message says why each detection was not taken.
Result<FaceBox> FindFaceBox(const FaceBoxOptions& options, const std::string& cascade_xml, const ColorImage& front_rgb,
                            const OrganizedPoints& front_points, const StationCalibration& front);

// Drops the pixels whose depth (z in the station's frame) is outside [near_z_m, far_z_m].
size_t CropToDepthRange(OrganizedPoints& points, double near_z_m, double far_z_m);

struct CaptureVolumeOptions {
  // An upright cylinder around the rig centre: radius, and how far below and above the centre
  // it reaches along the rig's up direction, metres (> 0).
  double radius_m = 0.30;
  double below_m = 0.45;
  double above_m = 0.35;
  // With a single station the centre is this far along its optical axis, metres.
  double single_station_distance_m = 1.2;
  Status Validate() const;
};

struct CaptureVolume {
  Eigen::Vector3d centre_rig = Eigen::Vector3d::Zero();  // where the stations' optical axes meet, least squares
  Eigen::Vector3d up_rig = Eigen::Vector3d::UnitY();     // mean of the stations' image-up directions
  double radius_m = 0, below_m = 0, above_m = 0;
};

Result<CaptureVolume> CalibratedCaptureVolume(const CaptureVolumeOptions& options, const RigCalibration& rig);

// Drops the pixels whose points, carried into the rig frame, fall outside the volume.
size_t CropToVolume(OrganizedPoints& points, const CaptureVolume& volume, const RigidTransform& rig_from_station);

}  // namespace hair::fusion
