#include "server/hair/segmentation.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc/edge_filter.hpp>

#include <algorithm>
#include <cmath>
#include <sstream>

#include <Eigen/Dense>

#include "common/core/stopwatch.h"
#include "server/hair/segmentation_internal.h"

namespace hair::strands {
namespace {

using internal::BoxText;
using internal::CheckPhoto;
using internal::CountNonZero;
using internal::Intersect;
using internal::LargestParts;
using internal::OrientedTexture;
using internal::ToPhotoMask;
using internal::ToRect;
using internal::Wrap;

PixelBox Grow(const PixelBox& b, double share, int w, int h) {
  const int dx = int(std::lround(b.width * share)), dy = int(std::lround(b.height * share));
  return Intersect({b.x - dx, b.y - dy, b.width + 2 * dx, b.height + 2 * dy}, w, h);
}

PixelBox BoundingBox(const Mask& m) {
  cv::Mat view(m.height, m.width, CV_8UC1, const_cast<uint8_t*>(m.data.data()));
  const cv::Rect r = cv::boundingRect(view);
  return {r.x, r.y, r.width, r.height};
}

// Fills the holes of a 0/255 image (parts of its complement not touching the border) smaller
// than max_area pixels.
void FillSmallHoles(cv::Mat& binary, double max_area) {
  cv::Mat holes = ~binary;
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(holes, labels, stats, centroids, 4, CV_32S);
  std::vector<uint8_t> fill(size_t(n), 0);
  for (int i = 1; i < n; ++i) {
    const int x = stats.at<int>(i, cv::CC_STAT_LEFT), y = stats.at<int>(i, cv::CC_STAT_TOP);
    const int w = stats.at<int>(i, cv::CC_STAT_WIDTH), h = stats.at<int>(i, cv::CC_STAT_HEIGHT);
    const bool touches = x == 0 || y == 0 || x + w == binary.cols || y + h == binary.rows;
    fill[size_t(i)] = !touches && stats.at<int>(i, cv::CC_STAT_AREA) <= max_area;
  }
  for (int y = 0; y < binary.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    uint8_t* b = binary.ptr<uint8_t>(y);
    for (int x = 0; x < binary.cols; ++x)
      if (fill[size_t(l[x])]) b[x] = 255;
  }
}

// One of GrabCut's colour models (OpenCV's layout: 5 weights, 5 means, 5 covariances, row-major)
// as a log-likelihood.
class ColourGmm {
 public:
  explicit ColourGmm(const cv::Mat& model) {
    const double* w = model.ptr<double>(0);
    const double* mean = w + kComponents;
    const double* cov = mean + 3 * kComponents;
    for (int k = 0; k < kComponents; ++k) {
      Eigen::Matrix3d c;
      for (int i = 0; i < 9; ++i) c(i / 3, i % 3) = cov[9 * k + i];
      if (c.determinant() <= 1e-9) c += Eigen::Matrix3d::Identity() * 0.01;
      inverse_[k] = c.inverse();
      mean_[k] = Eigen::Vector3d(mean[3 * k], mean[3 * k + 1], mean[3 * k + 2]);
      log_norm_[k] = w[k] > 0 ? std::log(w[k]) - 0.5 * std::log(c.determinant()) : -1e30;
    }
  }
  double LogLikelihood(const cv::Vec3b& px) const {
    double best = -1e30, sum = 0;
    double terms[kComponents];
    for (int k = 0; k < kComponents; ++k) {
      const Eigen::Vector3d d = Eigen::Vector3d(px[0], px[1], px[2]) - mean_[k];
      terms[k] = log_norm_[k] - 0.5 * d.dot(inverse_[k] * d);
      best = std::max(best, terms[k]);
    }
    for (double t : terms) sum += std::exp(t - best);
    return best + std::log(sum);
  }

 private:
  static constexpr int kComponents = 5;
  Eigen::Matrix3d inverse_[kComponents];
  Eigen::Vector3d mean_[kComponents];
  double log_norm_[kComponents];
};

// The photo's part around the head as the default works on it: a pyramid of the part (the
// refinement, texture and working scales), the prior region and the texture and colour measures
// at the working scale.
struct Workspace {
  bool has_region = false;  // the prior is the projected head region (else the head box)
  PixelBox head, part;      // photo px: the head box, and the part around it worked on
  double scale = 1, texture_scale = 1, refine_scale = 1;
  cv::Mat fine, textured, work;   // RGB; fine is empty without refinement
  cv::Mat region;                 // working scale, 255 = the (dilated) prior region
  cv::Mat coherence, energy;      // working scale, CV_32F: the oriented texture
  cv::Mat ycrcb, grey;            // working scale
  // Working scale, the hair seed candidates: the region's coherent, energetic pixels, and with
  // texture seeds its textured ones too.
  cv::Mat candidates;
  bool skin_test = true, backdrop_test = true;
  bool texture_seeds = false;  // textured pixels seed hair too (few are oriented: kinky hair)
};

cv::Mat Shrink(const cv::Mat& from, const PixelBox& p, double s) {
  cv::Mat to;
  const cv::Size size(std::max(1, int(std::lround(p.width * s))), std::max(1, int(std::lround(p.height * s))));
  cv::resize(from, to, size, 0, 0, cv::INTER_AREA);
  return to;
}

// The pyramid of the part, each scale shrunk from the one above, and the prior region at the
// working scale: the projected head, else the head box, dilated.
Workspace MakeWorkspace(const SegmentationOptions& o, const ColorImage& photo, const SegmentationPriors& priors, const PixelBox& head) {
  Workspace w;
  w.has_region = !priors.head_region.empty();
  w.head = head;
  w.part = Grow(head, o.box_margin, photo.width, photo.height);
  w.scale = std::min({1.0, double(o.work_width_px) / photo.width, double(o.max_work_side_px) / std::max(w.part.width, w.part.height)});
  w.texture_scale = std::min(1.0, w.scale * o.texture_upscale);
  w.refine_scale = std::max(o.refine_scale, w.texture_scale);
  const cv::Mat part = Wrap(photo)(ToRect(w.part));
  if (o.refine_scale > 0) w.fine = Shrink(part, w.part, w.refine_scale);
  w.textured = Shrink(w.fine.empty() ? part : w.fine, w.part, w.texture_scale);
  w.work = Shrink(w.textured, w.part, w.scale);
  const cv::Size ws = w.work.size();
  w.region = cv::Mat::zeros(ws, CV_8UC1);
  if (w.has_region) {
    cv::Mat full(photo.height, photo.width, CV_8UC1, const_cast<uint8_t*>(priors.head_region.data.data()));
    cv::resize(full(ToRect(w.part)), w.region, ws, 0, 0, cv::INTER_AREA);
    w.region = w.region > 0;
  } else {
    const double s = w.scale;
    const cv::Rect hb(int(std::floor((head.x - w.part.x) * s)), int(std::floor((head.y - w.part.y) * s)), int(std::ceil(head.width * s)),
                      int(std::ceil(head.height * s)));
    w.region(hb & cv::Rect(0, 0, ws.width, ws.height)).setTo(255);
  }
  const int grow_px = int(std::lround(o.region_dilate_fraction * head.width * w.scale));
  if (grow_px > 0) cv::dilate(w.region, w.region, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * grow_px + 1, 2 * grow_px + 1)));
  return w;
}

bool IsSkin(const SegmentationOptions& o, const cv::Vec3b& ycrcb) {
  return ycrcb[1] >= o.skin_min_cr && int(ycrcb[1]) - int(ycrcb[2]) >= o.skin_min_cr_minus_cb;
}

bool IsBackdrop(const SegmentationOptions& o, const cv::Vec3b& rgb, uint8_t grey) {
  const int chroma = std::max({rgb[0], rgb[1], rgb[2]}) - std::min({rgb[0], rgb[1], rgb[2]});
  return o.backdrop_min_grey >= 0 && grey > o.backdrop_min_grey && chroma < o.backdrop_max_chroma;
}

// Oriented texture, measured finer than the working scale (strands are a few DSLR px wide), and
// the colour tests: skin and backdrop veto hair seeds, unless the seed candidates' own median
// colour passes them (blond or red hair is skin-coloured by these tests, light hair backdrop-like).
// The candidates are the oriented pixels, and with texture seeds the textured ones too.
void MeasureTextureAndColour(const SegmentationOptions& o, Workspace* w) {
  const cv::Size ws = w->work.size();
  cv::Mat grey_fine, c, e;
  cv::cvtColor(w->textured, grey_fine, cv::COLOR_RGB2GRAY);
  OrientedTexture(grey_fine, o.gradient_sigma_px, o.tensor_sigma_px, &c, &e);
  cv::resize(c, w->coherence, ws, 0, 0, cv::INTER_AREA);
  cv::resize(e, w->energy, ws, 0, 0, cv::INTER_AREA);
  cv::cvtColor(w->work, w->ycrcb, cv::COLOR_RGB2YCrCb);
  cv::cvtColor(w->work, w->grey, cv::COLOR_RGB2GRAY);
  const cv::Mat oriented = (w->coherence > o.min_coherence) & (w->energy > o.min_energy) & w->region;
  const cv::Mat textured = (w->energy > o.texture_seed_energy) & w->region;
  const int n_oriented = cv::countNonZero(oriented), n_textured = cv::countNonZero(textured);
  w->texture_seeds = n_textured > 0 && n_oriented < o.texture_seed_share * n_textured;
  w->candidates = w->texture_seeds ? (oriented | textured) : oriented;
  if (cv::countNonZero(w->candidates) == 0) return;
  std::vector<uint8_t> channel[4];
  for (int y = 0; y < ws.height; ++y)
    for (int x = 0; x < ws.width; ++x)
      if (w->candidates.at<uint8_t>(y, x)) {
        const cv::Vec3b p = w->work.at<cv::Vec3b>(y, x);
        channel[0].push_back(p[0]), channel[1].push_back(p[1]), channel[2].push_back(p[2]);
        channel[3].push_back(w->ycrcb.at<cv::Vec3b>(y, x)[0]);
      }
  auto median = [](std::vector<uint8_t>& v) {
    std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  const cv::Vec3b m(median(channel[0]), median(channel[1]), median(channel[2]));
  cv::Mat one(1, 1, CV_8UC3, cv::Scalar(m[0], m[1], m[2])), one_ycrcb;
  cv::cvtColor(one, one_ycrcb, cv::COLOR_RGB2YCrCb);
  w->skin_test = !IsSkin(o, one_ycrcb.at<cv::Vec3b>(0, 0));
  w->backdrop_test = !IsBackdrop(o, m, median(channel[3]));
}

// GrabCut's seed mask: definite background outside the region (and, with a head box only, where
// the texture is smooth), probable hair where it is oriented (with texture seeds, also where it is
// textured) and not vetoed, probable background elsewhere. Counts the probable-hair and the other seeds.
cv::Mat SeedGrabCut(const SegmentationOptions& o, const Workspace& w, int* n_hair, int* n_bg) {
  const cv::Size ws = w.work.size();
  cv::Mat gc(ws, CV_8UC1);
  int n_definite_bg = 0;
  for (int y = 0; y < ws.height; ++y) {
    const cv::Vec3b* px = w.work.ptr<cv::Vec3b>(y);
    const cv::Vec3b* yc = w.ycrcb.ptr<cv::Vec3b>(y);
    const uint8_t *in = w.region.ptr<uint8_t>(y), *gr = w.grey.ptr<uint8_t>(y), *hair_like = w.candidates.ptr<uint8_t>(y);
    const float* en = w.energy.ptr<float>(y);
    uint8_t* g = gc.ptr<uint8_t>(y);
    for (int x = 0; x < ws.width; ++x) {
      // Without a head region the box is loose: its smooth pixels are surely not hair.
      if (!in[x] || (!w.has_region && en[x] < o.smooth_energy)) {
        g[x] = cv::GC_BGD;
        ++n_definite_bg;
        continue;
      }
      const bool vetoed = (w.skin_test && IsSkin(o, yc[x])) || (w.backdrop_test && IsBackdrop(o, px[x], gr[x]));
      g[x] = hair_like[x] && !vetoed ? cv::GC_PR_FGD : cv::GC_PR_BGD;
    }
  }
  // A region that covers the whole working part (a single photo whose box is all of it): its
  // outer ring's unoriented pixels are the backdrop.
  if (n_definite_bg == 0) {
    const int ring = std::max(2, int(0.03 * std::min(ws.width, ws.height)));
    for (int y = 0; y < ws.height; ++y)
      for (int x = 0; x < ws.width; ++x) {
        const bool edge = x < ring || y < ring || x >= ws.width - ring || y >= ws.height - ring;
        if (edge && gc.at<uint8_t>(y, x) == cv::GC_PR_BGD) gc.at<uint8_t>(y, x) = cv::GC_BGD;
      }
  }
  *n_hair = cv::countNonZero(gc == cv::GC_PR_FGD);
  *n_bg = int(gc.total()) - *n_hair;
  return gc;
}

// GrabCut on the undecided pixels' bounding box and a ring of definite background around it
// (the background model's samples nearby; farther definite pixels would only cost time). gc is
// the seed mask in, GrabCut's labels out.
Status RunGrabCut(const SegmentationOptions& o, const cv::Mat& work, cv::Mat& gc, cv::Mat* fgd_model, cv::Mat* bgd_model) {
  cv::Rect live = cv::boundingRect(gc != cv::GC_BGD);
  const int ring = std::max(8, int(0.05 * std::max(live.width, live.height)));
  live = cv::Rect(live.x - ring, live.y - ring, live.width + 2 * ring, live.height + 2 * ring) & cv::Rect(0, 0, work.cols, work.rows);
  try {
    cv::Mat gc_live = gc(live);
    cv::grabCut(work(live), gc_live, cv::Rect(), *bgd_model, *fgd_model, o.grabcut_iterations, cv::GC_INIT_WITH_MASK);
  } catch (const cv::Exception& e) {
    return Internal(std::string("segmentation: GrabCut failed: ") + e.what());
  }
  return Status::Ok();
}

// The 8-connected parts of `candidates` (0/255) that touch `seed` (0/255).
cv::Mat ConnectedTo(const cv::Mat& candidates, const cv::Mat& seed) {
  cv::Mat near, labels;
  cv::dilate(seed, near, cv::Mat());
  const int n = cv::connectedComponents(candidates, labels, 8, CV_32S);
  std::vector<uint8_t> touch(size_t(n), 0);
  for (int y = 0; y < labels.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    const uint8_t* s = near.ptr<uint8_t>(y);
    for (int x = 0; x < labels.cols; ++x)
      if (s[x] && l[x] > 0) touch[size_t(l[x])] = 255;
  }
  cv::Mat out(candidates.size(), CV_8UC1);
  for (int y = 0; y < labels.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    uint8_t* o = out.ptr<uint8_t>(y);
    for (int x = 0; x < labels.cols; ++x) o[x] = touch[size_t(l[x])];
  }
  return out;
}

// The working mask at the refinement scale. Inside a band around its boundary each pixel is hair
// when GrabCut's colour models' log-likelihood ratio plus a prior that leans to the coarse mask
// say so; beyond the band, oriented (at this finer scale) hair-coloured pixels of the prior region join the mask where they connect to it (thin
// strands at the silhouette, strand tips over the shoulders).
cv::Mat RefineBoundary(const SegmentationOptions& o, const Workspace& w, const cv::Mat& hair, const cv::Mat& fgd_model, const cv::Mat& bgd_model,
                       bool skin_veto) {
  const cv::Mat& fine = w.fine;
  const ColourGmm fg(fgd_model), bg(bgd_model);
  cv::Mat soft, band, reach, region;
  hair.convertTo(soft, CV_32F, 1.0 / 255);
  if (o.upsample_sigma_px > 0) cv::GaussianBlur(soft, soft, cv::Size(), o.upsample_sigma_px);
  cv::resize(soft, soft, fine.size(), 0, 0, cv::INTER_LINEAR);
  const cv::Mat k = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * o.band_px + 1, 2 * o.band_px + 1));
  cv::Mat outer;
  cv::dilate(hair, outer, k);
  cv::resize(outer, band, fine.size(), 0, 0, cv::INTER_NEAREST);
  cv::resize(w.region, region, fine.size(), 0, 0, cv::INTER_NEAREST);
  const int reach_px = int(std::lround(o.strand_reach_fraction * w.head.width * w.refine_scale));
  if (reach_px > 0) {
    // Within reach_px of the mask: a distance transform, O(1) per pixel (a dilation by a disc of
    // that radius costs its area per pixel: seconds on a whole photo).
    cv::Mat outside = soft <= 0.5f, distance;
    cv::distanceTransform(outside, distance, cv::DIST_L2, cv::DIST_MASK_PRECISE);
    reach = (distance <= float(reach_px)) & region & ~band;
  } else {
    reach = cv::Mat::zeros(fine.size(), CV_8UC1);
  }
  cv::Mat grey, coherence, energy, ycrcb;
  cv::cvtColor(fine, grey, cv::COLOR_RGB2GRAY);
  OrientedTexture(grey, o.gradient_sigma_px, o.tensor_sigma_px, &coherence, &energy);
  cv::cvtColor(fine, ycrcb, cv::COLOR_RGB2YCrCb);
  cv::Mat out(fine.size(), CV_8UC1), strands = cv::Mat::zeros(fine.size(), CV_8UC1);
  for (int y = 0; y < fine.rows; ++y) {
    const cv::Vec3b* px = fine.ptr<cv::Vec3b>(y);
    const cv::Vec3b* yc = ycrcb.ptr<cv::Vec3b>(y);
    const float *s = soft.ptr<float>(y), *co = coherence.ptr<float>(y), *en = energy.ptr<float>(y);
    const uint8_t *b = band.ptr<uint8_t>(y), *re = reach.ptr<uint8_t>(y);
    uint8_t *m = out.ptr<uint8_t>(y), *st = strands.ptr<uint8_t>(y);
    for (int x = 0; x < fine.cols; ++x) {
      m[x] = s[x] > 0.5f ? 255 : 0;
      if (!b[x] && !re[x]) continue;
      const bool vetoed = skin_veto && IsSkin(o, yc[x]);
      const double llr = fg.LogLikelihood(px[x]) - bg.LogLikelihood(px[x]);
      if (re[x]) {
        st[x] = co[x] > o.min_coherence && en[x] > o.min_energy && !vetoed && llr > 0 ? 255 : 0;
        continue;
      }
      const double score = llr + o.prior_weight * (2.0 * s[x] - 1.0);
      m[x] = score > 0 && !vetoed ? 255 : 0;
    }
  }
  cv::medianBlur(out, out, 3);
  if (reach_px > 0) out |= ConnectedTo(strands, out);
  return out;
}

// GrabCut's hair, closed and opened, its largest parts, small holes filled (0/255). *largest is
// the largest part's area (0: no hair).
cv::Mat CleanHair(const SegmentationOptions& o, const cv::Mat& gc, int* largest) {
  cv::Mat hair = (gc == cv::GC_FGD) | (gc == cv::GC_PR_FGD);
  if (o.open_px > 0) {
    // Closed first, so hair that GrabCut labelled stripe by stripe is not opened away.
    const cv::Mat disc = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * o.open_px + 1, 2 * o.open_px + 1));
    cv::morphologyEx(hair, hair, cv::MORPH_CLOSE, disc);
    cv::morphologyEx(hair, hair, cv::MORPH_OPEN, disc);
  }
  hair = LargestParts(hair, o.min_part_fraction, largest);
  FillSmallHoles(hair, o.max_hole_fraction * cv::countNonZero(hair));
  return hair;
}

// The mask's edge snapped to the photo's (SegmentationOptions::guided_*): a guided filter of the
// mask on its bounding box grown by two radii, the photo's colour as the guide. Returns the
// radius used (0: none).
int SnapEdgeToPhoto(const SegmentationOptions& o, const ColorImage& photo, const PixelBox& head, Mask* mask) {
  const int radius = int(std::lround(o.guided_radius_fraction * head.width));
  if (radius < 1) return 0;
  cv::Mat m(mask->height, mask->width, CV_8UC1, mask->data.data());
  cv::Rect box = cv::boundingRect(m);
  if (box.empty()) return 0;
  box = cv::Rect(box.x - 2 * radius, box.y - 2 * radius, box.width + 4 * radius, box.height + 4 * radius) & cv::Rect(0, 0, m.cols, m.rows);
  cv::Mat soft, snapped;
  m(box).convertTo(soft, CV_32F, 1.0 / 255);
  cv::ximgproc::guidedFilter(Wrap(photo)(box), soft, snapped, radius, o.guided_eps * 255.0 * 255.0);
  cv::Mat hair = snapped > float(o.guided_threshold);
  hair.copyTo(m(box));
  return radius;
}

// The head box the default works around: the priors' box, else the head region's bounding box,
// else the whole photo; clipped to the photo (empty when nothing of it is in the photo).
PixelBox HeadBoxOf(const ColorImage& photo, const SegmentationPriors& priors, PixelBox* asked) {
  PixelBox box = priors.head_box;
  if (box.empty() && !priors.head_region.empty()) box = BoundingBox(priors.head_region);
  if (box.empty() && priors.head_region.empty()) box = {0, 0, photo.width, photo.height};
  *asked = box;
  return Intersect(box, photo.width, photo.height);
}

}  // namespace

Status SegmentationOptions::Validate() const {
  auto bad = [](const std::string& m) { return InvalidArgument("segmentation: " + m); };
  if (work_width_px < 64) return bad("work_width_px must be >= 64, got " + std::to_string(work_width_px));
  if (max_work_side_px < 64) return bad("max_work_side_px must be >= 64, got " + std::to_string(max_work_side_px));
  if (!(box_margin >= 0)) return bad("box_margin must be >= 0");
  if (!(region_dilate_fraction >= 0)) return bad("region_dilate_fraction must be >= 0");
  if (!(texture_upscale >= 1)) return bad("texture_upscale must be >= 1");
  if (!(gradient_sigma_px > 0) || !(tensor_sigma_px > 0)) return bad("gradient_sigma_px and tensor_sigma_px must be > 0");
  if (!(min_coherence >= 0 && min_coherence <= 1)) return bad("min_coherence must be in [0, 1]");
  if (!(min_energy >= 0)) return bad("min_energy must be >= 0");
  if (skin_min_cr < 0 || skin_min_cr > 255 || skin_min_cr_minus_cb < -255 || skin_min_cr_minus_cb > 255)
    return bad("skin_min_cr must be in 0..255 and skin_min_cr_minus_cb in -255..255");
  if (backdrop_min_grey < -1 || backdrop_min_grey > 255 || backdrop_max_chroma < 0 || backdrop_max_chroma > 255)
    return bad("backdrop_min_grey must be -1 or 0..255 and backdrop_max_chroma 0..255");
  if (grabcut_iterations < 1) return bad("grabcut_iterations must be >= 1");
  if (!(min_part_fraction >= 0 && min_part_fraction <= 1) || !(max_hole_fraction >= 0 && max_hole_fraction <= 1))
    return bad("min_part_fraction and max_hole_fraction must be in [0, 1]");
  if (!(upsample_sigma_px >= 0)) return bad("upsample_sigma_px must be >= 0");
  if (open_px < 0) return bad("open_px must be >= 0");
  if (!(smooth_energy >= 0)) return bad("smooth_energy must be >= 0");
  if (!(texture_seed_share >= 0 && texture_seed_share <= 1)) return bad("texture_seed_share must be in [0, 1]");
  if (!(texture_seed_energy > 0)) return bad("texture_seed_energy must be > 0");
  if (!(refine_scale >= 0 && refine_scale <= 1)) return bad("refine_scale must be in [0, 1]");
  if (band_px < 1) return bad("band_px must be >= 1");
  if (!(prior_weight >= 0)) return bad("prior_weight must be >= 0");
  if (!(strand_reach_fraction >= 0)) return bad("strand_reach_fraction must be >= 0");
  if (!(guided_radius_fraction >= 0)) return bad("guided_radius_fraction must be >= 0");
  if (!(guided_eps > 0)) return bad("guided_eps must be > 0");
  if (!(guided_threshold > 0 && guided_threshold < 1)) return bad("guided_threshold must be in (0, 1)");
  return Status::Ok();
}

Result<SegmentationResult> SegmentHair(const SegmentationOptions& o, const ColorImage& photo, const SegmentationPriors& priors) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  HAIR_RETURN_IF_ERROR(CheckPhoto("segmentation", photo));
  const Stopwatch clock;
  const bool has_region = !priors.head_region.empty();
  if (has_region && (priors.head_region.width != photo.width || priors.head_region.height != photo.height ||
                     priors.head_region.data.size() != size_t(photo.width) * photo.height))
    return InvalidArgument("segmentation: the head region is " + std::to_string(priors.head_region.width) + "x" +
                           std::to_string(priors.head_region.height) + ", the photo " + std::to_string(photo.width) + "x" +
                           std::to_string(photo.height) + "; expected one size");
  SegmentationResult r;
  r.summary.method = "default";
  auto finish = [&](Termination t, const std::string& message) {
    if (r.mask.empty()) r.mask = Mask(photo.width, photo.height, 0);
    r.summary.termination = t;
    r.summary.message = message;
    r.summary.hair_pixels = CountNonZero(r.mask);
    r.summary.time_s = clock.ElapsedS();
    return r;
  };
  PixelBox asked;
  const PixelBox head = HeadBoxOf(photo, priors, &asked);
  if (head.empty()) {
    if (has_region && priors.head_box.empty())
      return finish(Termination::kFailed, "the head region is empty: nothing of the head projects into this photo");
    return InvalidArgument("segmentation: the head box " + BoxText(asked) + " does not overlap the " + std::to_string(photo.width) + "x" +
                           std::to_string(photo.height) + " photo");
  }
  r.summary.box = head;
  Workspace w = MakeWorkspace(o, photo, priors, head);
  r.summary.work_scale = w.scale;
  MeasureTextureAndColour(o, &w);
  r.summary.skin_test = w.skin_test;
  r.summary.backdrop_test = w.backdrop_test;
  r.summary.texture_seeds = w.texture_seeds;
  int n_hair = 0, n_bg = 0;
  cv::Mat gc = SeedGrabCut(o, w, &n_hair, &n_bg);
  r.summary.seed_hair_px = n_hair;
  r.summary.seed_background_px = n_bg;
  if (n_hair < 16 || n_bg < 16)
    return finish(Termination::kFailed, "too few seeds: " + std::to_string(n_hair) + " probable hair and " + std::to_string(n_bg) +
                                            " background working pixels, at least 16 of each needed");
  cv::Mat fgd_model, bgd_model;
  HAIR_RETURN_IF_ERROR(RunGrabCut(o, w.work, gc, &fgd_model, &bgd_model));
  int largest = 0;
  const cv::Mat hair = CleanHair(o, gc, &largest);
  if (largest == 0) return finish(Termination::kFailed, "GrabCut kept no hair");
  if (w.fine.empty()) {
    r.mask = ToPhotoMask(hair, w.part, photo.width, photo.height, o.upsample_sigma_px);
  } else {
    const cv::Mat refined = RefineBoundary(o, w, hair, fgd_model, bgd_model, o.skin_veto && w.skin_test);
    r.mask = ToPhotoMask(refined, w.part, photo.width, photo.height, 0.5);
  }
  r.summary.guided_radius_px = SnapEdgeToPhoto(o, photo, head, &r.mask);
  std::ostringstream msg;
  msg << (has_region ? "head region" : "head box") << " prior, " << n_hair << " hair and " << n_bg << " background seeds at scale " << w.scale;
  if (w.texture_seeds) msg << " (few pixels oriented: textured ones seeded hair too)";
  return finish(Termination::kConverged, msg.str());
}

}  // namespace hair::strands
