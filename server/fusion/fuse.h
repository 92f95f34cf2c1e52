// The fusion stage (thesis §3.2, §3.3.2): station clouds with their background removed, pairwise
// point-to-plane ICP around the ring, a pose graph that closes the loop, a refinement kept only
// when it makes the clouds overlap better, and the 360° merge.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "common/core/point_cloud.h"
#include "common/core/rig_calibration.h"
#include "common/core/status.h"
#include "common/core/summary.h"
#include "server/fusion/background.h"
#include "server/fusion/icp.h"
#include "server/fusion/joint_icp.h"
#include "server/fusion/pose_graph.h"
#include "server/fusion/station_cloud.h"

namespace hair::fusion {

enum class BackgroundMethod {
  kAuto,    // the face box when a face is found in the front view, else the capture volume
  kFace,    // the face box only; no face is an error
  kVolume,  // the calibrated capture volume
  kNone,    // keep everything the depth camera saw
};
const char* BackgroundMethodName(BackgroundMethod m);
Result<BackgroundMethod> ParseBackgroundMethod(const std::string& name);

struct FusionOptions {
  BackgroundMethod background = BackgroundMethod::kAuto;
  // The station whose Kinect RGB the face cascade runs on (the thesis's front view).
  int front_station = 1;
  // The cascade's XML text (empty: no face box; kAuto then uses the capture volume).
  std::string face_cascade_xml;
  FaceBoxOptions face;
  CaptureVolumeOptions volume;
  FlyingPixelOptions flying;
  OutlierOptions outliers;
  // Normals come from the (2r+1)^2 depth window around each pixel, 1..10.
  int normal_radius_px = 3;
  // Colour the points from the DSLR stills where the DSLR sees them.
  bool dslr_texture = true;
  DslrTextureOptions dslr;
  // Refine the calibrated poses with ICP and the pose graph.
  bool refine = true;
  // ICP, with the symmetric point-to-plane objective (along the mean of both points' normals;
  // hair-fuse --no-icp-symmetric for the target's normal alone) and a final pair distance of 5 mm
  // (FusionIcp, icp.h). From the calibrated rig it too finds poses whose overlap ties the
  // calibration's and whose RMSE is lower, but whose cloud is worse: the overlap test below turns
  // such a tie down.
  IcpOptions icp = FusionIcp();
  // ICP aligns only the points whose depth window is smoother than this (RMS from its plane,
  // metres; 0 = every point): skin and smooth surfaces, not the view-dependent depth of hair.
  double icp_max_roughness_m = 0.0012;
  // ICP aligns only the points whose normal is within this of the depth camera's line of sight,
  // degrees, (0, 90] (90 = every point): a surface seen edge-on has the noisiest depth and the
  // least certain normal.
  double icp_max_incidence_deg = 90;
  PoseGraphOptions graph;
  // Refine every station at once with joint ICP (joint_icp.h; hair-fuse --pairwise-icp for the
  // passes below). From a rig moved 1 deg / 1 cm it brings the fused cloud to 1.18x and 1.10x the
  // calibrated rig's RMS on rig seeds 1 and 2, whichever way the rig was moved, in about 10
  // iterations (0.1 s). Six passes of pairwise ICP and the pose graph reached 1.20x and 1.28x
  // (with a final pair distance of 1 cm), and left station 3 of seed 2 9.0 mm off along the
  // directions the data determines, against 3.5 mm with joint ICP. Both hold the stations to the
  // calibration with graph's priors.
  bool joint_icp = true;
  // With pairwise ICP: ICP and the pose graph run in passes, each aligning the pairs again from
  // the poses the last pass ended at, at most this many, 1..20 (1: the single pass of earlier
  // releases). The refinement stops once a pass moves no station by more than
  // refine_converged_deg and refine_converged_m (its origin), degrees and metres (>= 0). A station
  // held weakly creeps on by a few per cent a pass toward the optimum joint ICP reaches at once.
  int refine_passes = 6;
  double refine_converged_deg = 0.005;
  double refine_converged_m = 0.0001;
  // Joint ICP's JointIcpOptions::min_eigen_ratio.
  double joint_min_eigen_ratio = 1e-3;
  // A refinement that turns a station by more than this from its calibrated pose, or moves its
  // points by more than this (RMS), is not believed, degrees and metres: a calibration that far
  // off needs recalibrating, not ICP.
  double max_correction_deg = 10.0;
  double max_correction_m = 0.05;
  // A station whose refined pose differs from the given calibration by more than either of these
  // (turn, degrees; move of the station's origin, metres) is named in a drift warning: its
  // calibration has moved and the rig wants recalibrating (> 0). Only a refinement the overlap
  // test kept warns; the drift of one it turned down is still reported per station.
  double drift_warning_deg = 0.5;
  double drift_warning_m = 0.005;
  // A station's pose counts as determined by the data when every eigenvalue of its registration's
  // information (see StationObservability) is at least this share of the largest, [0, 1). ICP
  // holds directions under its min_eigen_ratio (1 %) still; on the round scene a station at 1.02 %
  // came back only half way from 1 deg / 1 cm (0.51 deg, 5.7 mm), so 5 % is asked for here.
  double determined_min_eigen_ratio = 0.05;
  // Overlap is scored on the sources thinned to this voxel, within fitness_distance_m, metres.
  double fitness_voxel_m = 0.004;
  double fitness_distance_m = 0.005;
  // The merged cloud keeps one point per voxel of this side, metres (0 = no downsampling).
  double voxel_m = 0.002;
  // Stations and pairs run on this many threads, 1..64.
  int threads = 2;
  Status Validate() const;
};

struct FilterStep {
  std::string name;
  size_t kept = 0, removed = 0;
};
// How well a station's ring pairs pin its pose down: the sum of the ICP information (J^T J over the
// point-to-plane variance) of the pairs it is in, for a turn and shift of the station with its
// neighbours held, written as a twist [w * size_m, v] about the centroid of the station's smooth
// points in the rig frame, with the rotation in metres at their RMS radius size_m (as ICP
// compares directions). A round head leaves the turn about its vertical axis nearly free.
struct StationObservability {
  bool computed = false;                               // false when the station had no successful pair
  double eigen_ratios[6] = {};                         // eigenvalues over the largest, ascending
  double min_eigen_ratio = 0;                          // eigen_ratios[0]
  double weakest_twist[6] = {};                        // the eigenvector of the smallest, [w * size_m, v] about centroid_rig (unit)
  double rotation_share = 0;                           // |w * size_m|^2 of that unit twist: 1 = a pure turn, 0 = a pure shift
  Eigen::Vector3d axis_rig = Eigen::Vector3d::Zero();  // its turn's axis (unit), or its shift's direction when rotation_share < 0.5
  double axis_from_up_deg = 0;                         // angle between that axis and the rig's up direction (the capture volume's), 0..90
  // Distance of the turn's axis from the capture volume's centre (where the calibrated optical
  // axes meet, least squares: within a few centimetres of the head, since no station aims exactly).
  double axis_offset_m = 0;
  Eigen::Vector3d centroid_rig = Eigen::Vector3d::Zero();
  double size_m = 0;
  bool determined = false;       // min_eigen_ratio >= FusionOptions::determined_min_eigen_ratio
  std::string Describe() const;  // "turn about an axis 3 deg from vertical, 12 mm from the centre", ...
};

// `refined` with the part of its move from `given` along the station's weakest direction taken out
// (the component of the move's twist, [w * size_m, v] about centroid_rig, along weakest_twist); for
// a determined station, or one without observability, `refined` itself. The drift warning uses it,
// and hair-eval calibration --fusion uses it to score a pose along the directions the data determines.
RigidTransform DeterminedPart(const StationObservability& ob, const RigidTransform& given, const RigidTransform& refined);

// The overlap test: a refinement is kept when its mean pair fitness (share of source points within
// fitness_distance_m) beats the calibration's by more than kFitnessTie. A tie is turned down however
// low the RMSE: from a good calibration ICP reaches the data's own optimum, a pose that overlaps
// as well with a lower RMSE, and is farther from the truth (a demo's live rig: fitness 0.2419 ->
// 0.2420, RMSE 1.823 -> 1.815 mm, the worst station 2.2 -> 4.7 mm from the truth).
inline constexpr double kFitnessTie = 1e-3;
bool OverlapsBetter(double fitness_before, double fitness_after);

// The refined pose against the given calibration, and whether that is a drift to warn about.
struct StationDrift {
  bool computed = false;  // false when the refinement did not run or the pose graph failed
  PoseError refined_vs_given;
  bool warning = false;  // past FusionOptions::drift_warning_deg or drift_warning_m, and the refinement was kept
};

struct StationReport {
  int station_id = 0;
  StationObservability observability;
  StationDrift drift;
  std::vector<FilterStep> steps;  // in order; the first is the valid depth readings
  DslrTextureSummary dslr;
  bool dslr_used = false;
};
struct PairReport {
  int target_station = 0, source_station = 0;
  IcpSummary icp;
  RigidTransform calibrated_target_from_source, icp_target_from_source;
  PoseError correction;  // how far ICP moved the pair from its calibrated relative pose
  bool used = false;     // the edge entered the pose graph
  OverlapScore before, after;
};

// termination: kConverged once the stations are fused, whether or not the refinement was kept
// (`decision` says why).
struct FusionSummary : StageSummary {
  FusionSummary() { message = "FuseStations was not called."; }
  std::string background;  // the method that ran
  FaceBox face;
  bool volume_used = false;
  CaptureVolume volume;
  std::vector<StationReport> stations;
  std::vector<PairReport> pairs;
  std::string refine_method;                            // "joint ICP" or "pairwise ICP and pose graph"; empty when none ran
  PoseGraphSummary graph;                               // the last pass's, with pairwise ICP
  JointIcpSummary joint;                                // with joint ICP
  int refine_passes = 0;                                // ICP and pose-graph passes whose poses stand
  std::vector<PoseError> pass_steps;                    // per pass, the largest turn and origin move of a station
  bool refined = false;                                 // the refined poses replaced the calibrated ones
  double max_correction_deg = 0, max_correction_m = 0;  // the largest turn and RMS point move the refinement proposed
  std::string decision;                                 // why they did or did not
  // One line per station whose refined pose moved past the drift thresholds, naming it and how
  // far: "station 3 calibration moved 0.92 deg, 11.3 mm (...): recalibrate the rig".
  std::vector<std::string> drift_warnings;
  double fitness_before = 0, fitness_after = 0, rmse_before_m = 0, rmse_after_m = 0;
  size_t merged_points = 0, fused_points = 0;
  std::map<std::string, double> times_s;  // per step
  std::string BriefReport() const;
};

struct FusionResult {
  std::vector<StationCloud> stations;  // in each station's own frame
  RigCalibration rig;                  // the calibration with the poses fusion used
  PointCloud fused;                    // rig frame, DSLR colour where a DSLR saw the point
  FusionSummary summary;
};

// Fuses the stations of one capture. A station missing from the rig file, or two inputs of
// one station, is an InvalidArgument naming it.
Result<FusionResult> FuseStations(const FusionOptions& options, const RigCalibration& rig, const std::vector<StationInput>& inputs);

// A station cloud in the rig frame, DSLR colour where seen and Kinect colour elsewhere.
PointCloud StationCloudInRig(const StationCloud& cloud, const RigidTransform& rig_from_station);
// One point per voxel: the mean position and colour, the mean normal renormalised (PCL VoxelGrid).
PointCloud VoxelDownsample(const PointCloud& cloud, double voxel_m);

}  // namespace hair::fusion
