// 2D hair segmentation of a DSLR photo (thesis §4.1): the default, a GrabCut seeded by what the rig
// knows (the fused head's projection, the studio backdrop, hair colour against skin, and the
// oriented texture of hair). Also the priors those need: a head box from a face detection, and
// the fused cloud's head region projected into a DSLR. The thesis's method, kept for comparison,
// is in segmentation_thesis.h (included here).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "common/core/rig_calibration.h"
#include "common/core/status.h"
#include "common/core/summary.h"
#include "common/core/types.h"
#include "server/hair/segmentation_thesis.h"
#include "server/hair/types.h"

namespace hair::strands {

// What the rig knows about where the head is in this photo. Both may be empty.
struct SegmentationPriors {
  // A box holding head and hair, photo px (from FindHeadBox, or an operator's); empty: the
  // bounding box of head_region; both empty: the whole photo.
  PixelBox head_box;
  // The photo's size: non-zero where the fused head-and-hair points project (ProjectRegion).
  Mask head_region;
};

// The default: GrabCut (OpenCV) on a working copy, seeded as definite background outside the
// (dilated) head region, probable hair where the texture is strongly oriented and not
// skin-coloured, probable background elsewhere inside; then the largest hair parts, holes filled,
// an upsampling of the soft mask to the photo's resolution, and an edge snap by a guided filter.
struct SegmentationOptions {
  // The working copy: the photo's part around the head box, shrunk so that the photo would be at
  // most this wide, px (>= 64). The DSLR's 4752 px shrink by ~7.4 at 640: GrabCut's cost; the
  // refinement below recovers the boundary at a finer scale.
  int work_width_px = 640;
  // ... and so that the working part is at most this many px on its longer side (>= 64): a small
  // photo's head fills it, and GrabCut's time goes with the working pixels.
  int max_work_side_px = 360;
  // The working part is the head box grown by this share of its size on every side (>= 0).
  double box_margin = 0.25;
  // The head region is dilated by this share of the head box's width before pixels outside it
  // are definite background (>= 0).
  double region_dilate_fraction = 0.04;
  // Orientation: structure tensor of the grey image (Sobel after a Gaussian of gradient_sigma_px,
  // tensor smoothed by a box of that standard deviation, tensor_sigma_px), at the working scale times texture_upscale (>= 1),
  // px at that scale (> 0).
  double texture_upscale = 2.0;
  double gradient_sigma_px = 1.0;
  double tensor_sigma_px = 3.0;
  // A pixel is oriented when its coherence (l1 - l2) / (l1 + l2) is above this (0..1) and its
  // gradient energy sqrt(l1 + l2) above min_energy grey levels per px (>= 0).
  double min_coherence = 0.5;
  double min_energy = 2.0;
  // With a head box only (no head region), pixels whose gradient energy is below this are
  // definite background, grey levels per px (>= 0; 0 = none): smooth skin, cloth and walls.
  double smooth_energy = 1.0;
  // Kinky and tightly coiled hair is strong texture without one orientation. Where the oriented
  // pixels are fewer than texture_seed_share (0..1; 0 = never) of the prior region's textured
  // ones (gradient energy above texture_seed_energy grey levels per px, > 0), every textured
  // pixel seeds hair, not only the oriented ones.
  double texture_seed_share = 0.3;
  double texture_seed_energy = 4.0;
  // Skin: a pixel whose Cr (YCrCb, 0..255) is at least skin_min_cr and whose Cr - Cb is at least
  // skin_min_cr_minus_cb is skin-coloured and never seeds hair.
  int skin_min_cr = 140;
  int skin_min_cr_minus_cb = 25;
  // Skin-coloured pixels are never hair in the refined mask (hair over a face leaves gaps of skin).
  // Either test is left out where the oriented pixels' median colour passes it (blond hair).
  bool skin_veto = true;
  // Backdrop: a pixel whose grey level is above this (0..255) and whose chroma (max - min of
  // R, G, B) is below backdrop_max_chroma is backdrop-like and never seeds hair; -1 disables.
  int backdrop_min_grey = 150;
  int backdrop_max_chroma = 40;
  // GrabCut iterations (>= 1).
  int grabcut_iterations = 2;
  // GrabCut's hair is closed, then opened, by a disc of this radius, working px (>= 0): thin dark
  // things (a light stand's pole) go; the refinement brings back the hair's fine edge.
  int open_px = 2;
  // Hair parts smaller than this share of the largest are dropped (0..1); holes smaller than
  // max_hole_fraction of the hair area are filled (0..1).
  double min_part_fraction = 0.05;
  double max_hole_fraction = 0.01;
  // The working mask is blurred by a Gaussian of this sigma, working px (>= 0, 0 = none), before
  // it is resized to the photo and thresholded at one half: smooth edges instead of blocks.
  double upsample_sigma_px = 0.8;
  // Edge refinement at this scale of the photo ((0, 1], 0 = none; at least the texture's scale):
  // within band_px working px (>= 1) of the working mask's boundary a pixel is hair when GrabCut's
  // colour models' log-likelihood ratio plus prior_weight (>= 0) times the upsampled working
  // mask's lean (-1 outside .. +1 inside) is positive.
  double refine_scale = 0.5;
  int band_px = 3;
  double prior_weight = 1.0;
  // Beyond the band, up to this share of the head box's width (>= 0, 0 = none) outside the mask,
  // pixels of the prior region that are oriented at the refinement scale (min_coherence,
  // min_energy) and that the colour models call hair join the mask where they touch it: thin
  // strands at the silhouette, strand tips over the shoulders.
  double strand_reach_fraction = 0.12;
  // Last, the mask's edge snaps to the photo's: a guided filter (OpenCV ximgproc) of the mask,
  // with the photo as its guide at the photo's scale, thresholded at guided_threshold (in (0, 1)).
  // The filter fits the mask as a linear function of the colour in each window, so the gaps
  // between wisps that the coarse mask filled drop out where their colour differs from the hair
  // beside them (shadowed skin of the hair's own colour stays). Window radius as a share of the head box's width (>= 0, 0 = none;
  // 0.02 is 25 px on a DSLR head, 8 px on a 400 px portrait), regularisation guided_eps in
  // (grey level / 255)^2 (> 0): below it a window's colour variance is noise and the mask there
  // stays as it was. A threshold above one half drops what the filter leaves doubtful.
  double guided_radius_fraction = 0.02;
  double guided_eps = 0.001;
  double guided_threshold = 0.55;
  Status Validate() const;
};

// Errors: an empty photo, a head region not of the photo's size, a head box that does not overlap
// the photo. A photo where no hair is seeded is a result with termination kFailed and an empty mask.
Result<SegmentationResult> SegmentHair(const SegmentationOptions& options, const ColorImage& photo, const SegmentationPriors& priors);

// A box holding head and hair from a face detection, for a single photo without one.
struct HeadBoxOptions {
  // The cascade runs on a grey copy at most this wide, px (>= 64).
  int detect_width_px = 800;
  // OpenCV cascade parameters: pyramid step (> 1), neighbours a detection needs (>= 1), and the
  // smallest face as a share of the detection image's shorter side (0..1).
  double scale_factor = 1.1;
  int min_neighbours = 4;
  double min_face_fraction = 0.06;
  // The face rectangle (w x h) grows by these multiples of its width to the sides and of its
  // height above and below (>= 0), to hold hair down to the shoulders.
  double grow_sides = 0.9;
  double grow_up = 0.8;
  double grow_down = 1.4;
  // Without a face: pixels of the detection image whose structure-tensor coherence is above
  // fallback_min_coherence (0..1) and gradient energy above fallback_min_energy grey levels per px
  // (>= 0), or whose energy is 2.5 times that, are hair-like texture; the box holds them.
  double fallback_min_coherence = 0.5;
  double fallback_min_energy = 4.0;
  // A face whose grown box holds less than this share (0..1) of that hair-like texture is
  // doubtful (the cascade can fire on a shoulder in a back view): the box then also holds the
  // texture's box.
  double min_face_texture_share = 0.33;
  Status Validate() const;
};

struct HeadBox {
  PixelBox box;             // photo px, inside the photo
  bool face_found = false;  // false: the fallback box
  bool face_doubtful = false;  // the face's box held little of the photo's hair-like texture
  PixelBox face;            // the face taken, photo px (empty when none)
  int detections = 0;       // what the cascade returned
  std::string message;      // how the box was found, for a person
};

// The largest face the cascade (the XML text of an OpenCV cascade, e.g. Debian opencv-data's
// haarcascade_frontalface_default.xml) finds, grown into a box for the hair. Without a face (a
// back view) the box holds the photo's strongly oriented texture (hair), and the message says so;
// where there is none, the whole photo. Errors: an empty photo, a
// cascade that does not parse.
Result<HeadBox> FindHeadBox(const HeadBoxOptions& options, const ColorImage& photo, const std::string& face_cascade_xml_text);

// The fused cloud's head-and-hair part, rig frame. Assumes the rig frame's +Y is up and the cloud
// holds one person (background removed): the top is the top of the head.
struct HeadRegionOptions {
  // Points within this far below the cloud's top are kept, metres (> 0): head and hair to the
  // shoulders.
  double depth_below_top_m = 0.40;
  // The top is this upper percentile of heights, so that a few stray points do not set it (0..10).
  double top_percentile = 0.2;
  // Points farther than this from the kept points' vertical axis (their median x, z) are
  // outliers, metres (> 0).
  double max_radius_m = 0.22;
  Status Validate() const;
};

// Errors: bad options. An empty cloud gives no points.
Result<std::vector<Eigen::Vector3f>> HeadRegionPoints(const HeadRegionOptions& options, const std::vector<Eigen::Vector3f>& fused_rig);

// The DSLR pixels where rig-frame points project (rig -> station by rig_from_station's inverse,
// then rgb_from_depth, dslr_from_rgb and the DSLR's intrinsics with distortion), each point a
// disc of radius dilate_px, then closed by the same radius so the sparse cloud reads as a
// region. A mask of the DSLR's size (station.dslr width x height).
Mask ProjectRegion(const StationCalibration& station, const std::vector<Eigen::Vector3f>& points_rig, int dilate_px);

}  // namespace hair::strands
