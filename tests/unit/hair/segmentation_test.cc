#include "server/hair/segmentation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include "server/eval/mask_metrics.h"
#include "server/export/overlay.h"

namespace hair::strands {
namespace {

constexpr double kPi = 3.14159265358979;

// A studio portrait in miniature: a plain light backdrop, a dark smooth shirt, a skin-coloured
// face disc, and hair around and above it whose brown is striped along a slowly turning
// direction (strands ~6 px apart), with sensor noise. `truth` is the hair.
struct Scene {
  ColorImage photo;
  Mask truth;
  PixelBox head_box;  // face and hair, grown a little
  Mask head_region;   // face and hair, dilated: what a fused head would project to
};

// With `kinky`, the hair is an isotropic speckle (noise averaged over 5 x 5 px: blobs of a few px)
// instead of stripes: strong texture without one orientation, as tightly coiled hair photographs.
Scene MakeScene(bool back_view = false, uint64_t seed = 7, bool kinky = false) {
  const int w = 800, h = 640;
  Scene s{ColorImage(w, h), Mask(w, h), {}, Mask(w, h)};
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, 3);
  std::vector<double> speckle(size_t(w) * h, 0.0);
  if (kinky) {
    std::normal_distribution<double> unit(0, 1);
    std::vector<double> raw(speckle.size());
    for (double& v : raw) v = unit(rng);
    for (int y = 2; y + 2 < h; ++y)
      for (int x = 2; x + 2 < w; ++x) {
        double sum = 0;
        for (int dy = -2; dy <= 2; ++dy)
          for (int dx = -2; dx <= 2; ++dx) sum += raw[size_t(y + dy) * w + x + dx];
        speckle[size_t(y) * w + x] = 40 * sum / 5;  // the mean of 25 has sigma 1/5: back to 40 grey levels
      }
  }
  const double fx = 400, fy = 330, fr = 85;  // face disc
  auto clamp = [](double v) { return uint8_t(std::lround(std::min(255.0, std::max(0.0, v)))); };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double dxh = (x - 400) / 150.0, dyh = (y - 300) / 190.0;
      const bool in_hair_blob = dxh * dxh + dyh * dyh < 1 && y < 470;
      const bool in_face = !back_view && std::hypot(x - fx, y - fy) < fr;
      const bool in_neck = !back_view && std::abs(x - fx) < 45 && y >= fy && y < 470;
      const bool in_shirt = y >= 470 && std::abs(x - 400) < 260;
      const bool hair = in_hair_blob && !in_face && !in_neck;
      double r = 205, g = 200, b = 190;  // backdrop
      if (in_shirt) r = 50, g = 60, b = 100;
      if (in_face || in_neck) r = 225, g = 180, b = 150;
      if (hair) {
        // Wavy, mostly vertical strands: the level lines of u, |grad u| within 8% of 1, so the
        // stripes are 6 px apart everywhere.
        const double u = (x - 400) + 25 * std::sin(y / 60.0);
        const double stripe = kinky ? speckle[size_t(y) * w + x] : 35 * std::sin(2 * kPi * u / 6.0);
        r = 95 + stripe, g = 72 + stripe, b = 52 + stripe * 0.8;
        s.truth.at(x, y) = 255;
      }
      if (in_hair_blob || in_face || in_neck) s.head_region.at(x, y) = 255;
      uint8_t* px = &s.photo.rgb[3 * (size_t(y) * w + x)];
      px[0] = clamp(r + noise(rng)), px[1] = clamp(g + noise(rng)), px[2] = clamp(b + noise(rng));
    }
  s.head_box = {230, 90, 340, 400};
  return s;
}

double Iou(const Mask& m, const Mask& t) {
  auto s = eval::ScoreMask(m.data, m.width, m.height, t.data, t.width, t.height);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return s.ok() ? s->iou : 0;
}

TEST(SegmentationTest, DefaultsAreValid) {
  EXPECT_TRUE(ThesisSegmentationOptions{}.Validate().ok());
  EXPECT_TRUE(SegmentationOptions{}.Validate().ok());
  EXPECT_TRUE(HeadBoxOptions{}.Validate().ok());
  EXPECT_TRUE(HeadRegionOptions{}.Validate().ok());
}

TEST(SegmentationTest, ValidateNamesTheBadField) {
  ThesisSegmentationOptions t;
  t.dilation_px = 4;
  EXPECT_NE(t.Validate().message().find("dilation_px"), std::string::npos);
  t = {};
  t.threshold = 300;
  EXPECT_NE(t.Validate().message().find("threshold"), std::string::npos);
  SegmentationOptions s;
  s.work_width_px = 10;
  EXPECT_NE(s.Validate().message().find("work_width_px"), std::string::npos);
  s = {};
  s.min_coherence = 1.5;
  EXPECT_NE(s.Validate().message().find("min_coherence"), std::string::npos);
  s = {};
  s.refine_scale = 2;
  EXPECT_NE(s.Validate().message().find("refine_scale"), std::string::npos);
  s = {};
  s.texture_seed_share = -0.1;
  EXPECT_NE(s.Validate().message().find("texture_seed_share"), std::string::npos);
  s = {};
  s.texture_seed_energy = 0;
  EXPECT_NE(s.Validate().message().find("texture_seed_energy"), std::string::npos);
  s = {};
  s.guided_threshold = 1;
  EXPECT_NE(s.Validate().message().find("guided_threshold"), std::string::npos);
  s = {};
  s.guided_eps = 0;
  EXPECT_NE(s.Validate().message().find("guided_eps"), std::string::npos);
  HeadBoxOptions hb;
  hb.scale_factor = 1.0;
  EXPECT_NE(hb.Validate().message().find("scale_factor"), std::string::npos);
  hb = {};
  hb.min_face_texture_share = 2;
  EXPECT_NE(hb.Validate().message().find("min_face_texture_share"), std::string::npos);
  HeadRegionOptions hr;
  hr.depth_below_top_m = 0;
  EXPECT_NE(hr.Validate().message().find("depth_below_top_m"), std::string::npos);
}

// Both methods find the striped hair; the default beats the thesis's, which takes the dark
// shirt in its box as hair too. Bounds: the default sees texture and colour and should miss
// little more than its boundary (0.9); the thesis's threshold is right on the hair itself, so
// its IoU is well above chance but held down by the shirt (0.5).
TEST(SegmentationTest, BothMethodsFindStripedHairAndTheDefaultIsBetter) {
  const Scene s = MakeScene();
  auto thesis = SegmentHairThesis({}, s.photo, s.head_box);
  ASSERT_TRUE(thesis.ok()) << thesis.status().ToString();
  EXPECT_NE(thesis->summary.termination, Termination::kFailed) << thesis->summary.message;
  auto with_box = SegmentHair({}, s.photo, {s.head_box, {}});
  ASSERT_TRUE(with_box.ok()) << with_box.status().ToString();
  EXPECT_EQ(with_box->summary.termination, Termination::kConverged) << with_box->summary.message;
  auto with_region = SegmentHair({}, s.photo, {{}, s.head_region});
  ASSERT_TRUE(with_region.ok()) << with_region.status().ToString();
  const double iou_thesis = Iou(thesis->mask, s.truth), iou_box = Iou(with_box->mask, s.truth), iou_region = Iou(with_region->mask, s.truth);
  EXPECT_GT(iou_thesis, 0.5);
  EXPECT_GT(iou_box, 0.9);
  EXPECT_GT(iou_region, 0.9);
  EXPECT_GT(iou_box, iou_thesis);
  EXPECT_GT(iou_region, iou_thesis);
  EXPECT_EQ(with_region->summary.method, "default");
  EXPECT_EQ(thesis->summary.method, "thesis");
  EXPECT_GT(with_region->summary.hair_pixels, 0u);
  EXPECT_GT(with_region->summary.seed_hair_px, 0);
  std::cout << "IoU: thesis " << iou_thesis << ", default with a box " << iou_box << ", with a head region " << iou_region << "\n";
}

// Strand tips hanging from the hair's lower edge: 3 px wide strands, 14 px apart, 26 px long,
// the hair's brown. The head region holds them (the fused head's
// projection does: hair over the shoulders is part of the head's cloud). GrabCut at its working
// scale takes few of them; the strand reach, the refinement's oriented hair-coloured pixels that
// touch the mask, brings them back. Measured: tip recall 0.67 with the reach, 0.09 without.
TEST(SegmentationTest, StrandReachTakesThinStrandTipsOverTheShirt) {
  Scene s = MakeScene();
  Mask tips(s.photo.width, s.photo.height);
  for (int x0 = 270; x0 <= 520; x0 += 14) {
    if (std::abs(x0 - 400) < 60) continue;  // under the neck: no hair above to hang from
    int bottom = 0;                         // the hair's lowest row above the strand
    for (int y = 0; y < s.photo.height; ++y)
      if (s.truth.at(x0, y)) bottom = y;
    for (int y = bottom + 1; y < bottom + 27; ++y)
      for (int x = x0; x < x0 + 3; ++x) {
        if (s.truth.at(x, y)) continue;
        uint8_t* px = &s.photo.rgb[3 * (size_t(y) * s.photo.width + x)];
        px[0] = 95, px[1] = 72, px[2] = 52;
        s.truth.at(x, y) = 255, tips.at(x, y) = 255;
        for (int dy = -12; dy <= 12; ++dy)
          for (int dx = -12; dx <= 12; ++dx) s.head_region.at(x + dx, y + dy) = 255;
      }
  }
  auto tip_recall = [&](const Mask& m) {
    size_t hit = 0, all = 0;
    for (size_t i = 0; i < m.data.size(); ++i)
      if (tips.data[i]) all += 1, hit += m.data[i] != 0;
    return double(hit) / double(all);
  };
  SegmentationOptions without;
  without.strand_reach_fraction = 0;
  auto with_reach = SegmentHair({}, s.photo, {{}, s.head_region});
  auto no_reach = SegmentHair(without, s.photo, {{}, s.head_region});
  ASSERT_TRUE(with_reach.ok() && no_reach.ok());
  const double r_with = tip_recall(with_reach->mask), r_without = tip_recall(no_reach->mask);
  std::cout << "tip recall: with the reach " << r_with << ", without " << r_without << "; IoU " << Iou(with_reach->mask, s.truth) << " / "
            << Iou(no_reach->mask, s.truth) << "\n";
  EXPECT_GT(r_with, 0.55);
  EXPECT_GT(r_with, r_without + 0.15);
  EXPECT_GE(Iou(with_reach->mask, s.truth), Iou(no_reach->mask, s.truth));
}

// Wisps at the hair's lower edge: 6 px wide, 6 px of backdrop between them, 40 px long, the hair's
// brown. The working scale and the refinement fill the gaps between them; the edge snap, a
// guided filter with the photo as its guide, opens them again where the backdrop shows. Scored
// on the wisps' rows only, where the gaps are. Measured when written: IoU there 0.70 with the
// snap, 0.64 without (most of the rest is the wisps' lower ends, which neither reaches).
TEST(SegmentationTest, EdgeSnapOpensTheGapsBetweenWisps) {
  Scene s = MakeScene();
  Mask zone(s.photo.width, s.photo.height);
  for (int x0 = 270; x0 <= 520; x0 += 12) {
    if (std::abs(x0 - 400) < 60) continue;  // under the neck
    int bottom = 0;
    for (int y = 0; y < s.photo.height; ++y)
      if (s.truth.at(x0, y)) bottom = y;
    for (int y = bottom + 1; y < bottom + 41; ++y)
      for (int x = x0 - 6; x < x0 + 6; ++x) {
        zone.at(x, y) = 255;
        for (int dy = -12; dy <= 12; ++dy)
          for (int dx = -12; dx <= 12; ++dx) s.head_region.at(x + dx, y + dy) = 255;
        if (x >= x0 || s.truth.at(x, y)) continue;
        uint8_t* px = &s.photo.rgb[3 * (size_t(y) * s.photo.width + x)];
        px[0] = 95, px[1] = 72, px[2] = 52;
        s.truth.at(x, y) = 255;
      }
  }
  auto zone_iou = [&](const Mask& m) {
    size_t both = 0, either = 0;
    for (size_t i = 0; i < m.data.size(); ++i)
      if (zone.data[i]) both += m.data[i] && s.truth.data[i], either += m.data[i] || s.truth.data[i];
    return double(both) / double(either);
  };
  SegmentationOptions snap;
  snap.work_width_px = 320;  // a coarse working scale (0.4; a DSLR's is ~0.2): GrabCut fills the gaps
  SegmentationOptions no_snap = snap;
  no_snap.guided_radius_fraction = 0;
  auto snapped = SegmentHair(snap, s.photo, {{}, s.head_region});
  auto unsnapped = SegmentHair(no_snap, s.photo, {{}, s.head_region});
  ASSERT_TRUE(snapped.ok() && unsnapped.ok());
  const double with = zone_iou(snapped->mask), without = zone_iou(unsnapped->mask);
  std::cout << "wisp rows IoU: with the edge snap " << with << ", without " << without << "; whole IoU " << Iou(snapped->mask, s.truth) << " / "
            << Iou(unsnapped->mask, s.truth) << "; radius " << snapped->summary.guided_radius_px << " px\n";
  EXPECT_GT(snapped->summary.guided_radius_px, 0);
  EXPECT_EQ(unsnapped->summary.guided_radius_px, 0);
  EXPECT_GT(with, without + 0.03);
  EXPECT_GE(Iou(snapped->mask, s.truth), Iou(unsnapped->mask, s.truth));
}

// Kinky hair (a back view of speckled hair on the backdrop, a head box only): few pixels are
// oriented, so the textured ones seed hair too, and the default finds the hair; oriented seeds
// alone find none of it. Measured when written: IoU 1.00 with texture seeds; without, GrabCut
// keeps no hair (IoU 0). The speckle's brown passes the skin test: the seeds' median colour turns it off.
TEST(SegmentationTest, KinkyHairIsSeededByItsTexture) {
  const Scene s = MakeScene(true, 7, true);
  auto with = SegmentHair({}, s.photo, {s.head_box, {}});
  ASSERT_TRUE(with.ok()) << with.status().ToString();
  SegmentationOptions oriented_only;
  oriented_only.texture_seed_share = 0;
  auto without = SegmentHair(oriented_only, s.photo, {s.head_box, {}});
  ASSERT_TRUE(without.ok()) << without.status().ToString();
  const double iou_with = Iou(with->mask, s.truth), iou_without = Iou(without->mask, s.truth);
  std::cout << "kinky hair IoU: texture seeds " << iou_with << " (" << with->summary.message << "), oriented only " << iou_without << " ("
            << without->summary.message << ")\n";
  EXPECT_TRUE(with->summary.texture_seeds);
  EXPECT_FALSE(without->summary.texture_seeds);
  EXPECT_NE(with->summary.message.find("textured"), std::string::npos);
  EXPECT_GT(iou_with, 0.85);
  EXPECT_GT(iou_with, iou_without + 0.2);
  // Striped hair is oriented: the texture seeds stay off and the mask is the same.
  const Scene striped = MakeScene(true);
  auto a = SegmentHair({}, striped.photo, {striped.head_box, {}});
  auto b = SegmentHair(oriented_only, striped.photo, {striped.head_box, {}});
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_FALSE(a->summary.texture_seeds);
  EXPECT_EQ(a->mask.data, b->mask.data);
}

// A smooth image has no oriented texture: nothing seeds hair, and the default says so.
TEST(SegmentationTest, NoTextureIsAFailedResultNotAnError) {
  ColorImage flat(200, 150);
  std::fill(flat.rgb.begin(), flat.rgb.end(), uint8_t(180));
  auto r = SegmentHair({}, flat, {});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->summary.termination, Termination::kFailed);
  EXPECT_NE(r->summary.message.find("seeds"), std::string::npos);
  EXPECT_EQ(r->summary.hair_pixels, 0u);
  EXPECT_EQ(r->mask.width, 200);
}

TEST(SegmentationTest, BadInputsAreErrors) {
  const Scene s = MakeScene();
  auto empty = SegmentHair({}, ColorImage(), {});
  ASSERT_FALSE(empty.ok());
  EXPECT_NE(empty.status().message().find("empty"), std::string::npos);
  auto wrong_region = SegmentHair({}, s.photo, {{}, Mask(10, 10, 255)});
  ASSERT_FALSE(wrong_region.ok());
  EXPECT_NE(wrong_region.status().message().find("10x10"), std::string::npos);
  EXPECT_NE(wrong_region.status().message().find("800x640"), std::string::npos);
  auto outside = SegmentHair({}, s.photo, {{2000, 2000, 50, 50}, {}});
  EXPECT_FALSE(outside.ok());
  auto thesis_outside = SegmentHairThesis({}, s.photo, {-500, 0, 100, 100});
  ASSERT_FALSE(thesis_outside.ok());
  EXPECT_NE(thesis_outside.status().message().find("does not overlap"), std::string::npos);
  EXPECT_FALSE(SegmentHairThesis({}, ColorImage(), {}).ok());
  SegmentationOptions bad;
  bad.grabcut_iterations = 0;
  EXPECT_FALSE(SegmentHair(bad, s.photo, {}).ok());
}

TEST(SegmentationTest, AnEmptyHeadRegionIsAFailedResult) {
  const Scene s = MakeScene();
  auto r = SegmentHair({}, s.photo, {{}, Mask(s.photo.width, s.photo.height, 0)});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->summary.termination, Termination::kFailed);
}

std::string ReadText(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

constexpr const char* kCascade = "/usr/share/opencv4/haarcascades/haarcascade_frontalface_default.xml";

// The miniature portrait seen from behind has no face: the fallback box holds the striped hair,
// and the message says there was no face.
TEST(SegmentationTest, HeadBoxWithoutAFaceFallsBackToTheTexture) {
  const std::string xml = ReadText(kCascade);
  if (xml.empty()) GTEST_SKIP() << kCascade << " is missing: install Debian's opencv-data";
  const Scene s = MakeScene(true);
  auto b = FindHeadBox({}, s.photo, xml);
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_FALSE(b->face_found) << b->message;
  EXPECT_NE(b->message.find("no face"), std::string::npos);
  // The hair spans x 250..550, y 110..470: the box holds most of it and is not the whole photo.
  EXPECT_LE(b->box.x, 270);
  EXPECT_GE(b->box.x + b->box.width, 530);
  EXPECT_LE(b->box.y, 130);
  EXPECT_LT(b->box.width * b->box.height, 0.8 * s.photo.width * s.photo.height);
}

TEST(SegmentationTest, HeadBoxRejectsABadCascade) {
  const Scene s = MakeScene();
  auto b = FindHeadBox({}, s.photo, "<not a cascade/>");
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.status().message().find("cascade"), std::string::npos);
  EXPECT_FALSE(FindHeadBox({}, ColorImage(), "").ok());
}

// A head of points (a sphere of 0.1 m at the rig origin), a body far below it, and one stray
// point beside the head: the region keeps the head and drops the rest.
TEST(SegmentationTest, HeadRegionPointsKeepsTheHead) {
  std::vector<Eigen::Vector3f> cloud;
  std::mt19937 rng(3);
  std::normal_distribution<float> n(0, 1);
  for (int i = 0; i < 2000; ++i) {
    Eigen::Vector3f d(n(rng), n(rng), n(rng));
    cloud.push_back(0.1f * d.normalized());
  }
  for (int i = 0; i < 1000; ++i) cloud.push_back(Eigen::Vector3f(0.2f * n(rng), -0.6f - 0.1f * std::abs(n(rng)), 0.1f * n(rng)));
  cloud.push_back(Eigen::Vector3f(0.5f, 0.0f, 0.0f));
  auto r = HeadRegionPoints({}, cloud);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->size(), 2000u);
  for (const auto& p : *r) EXPECT_LT(p.norm(), 0.11f);
  auto none = HeadRegionPoints({}, {});
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
}

// Identity extrinsics: a point on the optical axis lands on the principal point, dilated into a
// disc of about dilate_px; far from it the mask is empty.
TEST(SegmentationTest, ProjectRegionDrawsDilatedPoints) {
  StationCalibration st;
  st.dslr.width = 400, st.dslr.height = 300;
  st.dslr.fx = st.dslr.fy = 500, st.dslr.cx = 200, st.dslr.cy = 150;
  st.rig_from_station = RigidTransform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, -1));  // station 1 m behind the origin
  const Mask m = ProjectRegion(st, {Eigen::Vector3f(0, 0, 0)}, 20);
  ASSERT_EQ(m.width, 400);
  ASSERT_EQ(m.height, 300);
  EXPECT_NE(m.at(200, 150), 0);
  EXPECT_NE(m.at(212, 150), 0);
  EXPECT_EQ(m.at(240, 150), 0);
  EXPECT_EQ(m.at(10, 10), 0);
  EXPECT_TRUE(ProjectRegion(StationCalibration{}, {}, 5).empty());
}

TEST(MaskMetricsTest, CountsAndRatios) {
  // mask: 4 pixels on, truth: 3, overlap 2 -> IoU 2/5, precision 2/4, recall 2/3.
  const std::vector<uint8_t> mask = {255, 255, 255, 255, 0, 0}, truth = {0, 0, 1, 1, 1, 0};
  auto s = eval::ScoreMask(mask, truth, 3, 2);
  ASSERT_TRUE(s.ok());
  EXPECT_DOUBLE_EQ(s->iou, 0.4);
  EXPECT_DOUBLE_EQ(s->precision, 0.5);
  EXPECT_NEAR(s->recall, 2.0 / 3, 1e-12);
  EXPECT_EQ(s->true_positive, 2u);
  EXPECT_EQ(s->false_positive, 2u);
  EXPECT_EQ(s->false_negative, 1u);
  auto both_empty = eval::ScoreMask(std::vector<uint8_t>(6, 0), std::vector<uint8_t>(6, 0), 3, 2);
  ASSERT_TRUE(both_empty.ok());
  EXPECT_EQ(both_empty->iou, 1.0);
}

TEST(MaskMetricsTest, SizeMismatchNamesBothSizes) {
  const std::vector<uint8_t> a(12, 0), b(15, 0);
  auto s = eval::ScoreMask(a, 4, 3, b, 5, 3);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("4x3"), std::string::npos);
  EXPECT_NE(s.status().message().find("5x3"), std::string::npos);
  EXPECT_FALSE(eval::ScoreMask(a, b, 4, 3).ok());
  EXPECT_FALSE(eval::ScoreMask(a, a, 0, 3).ok());
}

TEST(OverlayTest, MaskOverlayTintsTheMaskAndShrinks) {
  ColorImage photo(200, 100);
  std::fill(photo.rgb.begin(), photo.rgb.end(), uint8_t(128));
  Mask m(200, 100);
  for (int y = 20; y < 80; ++y)
    for (int x = 50; x < 150; ++x) m.at(x, y) = 255;
  auto img = DrawMaskOverlay(photo, m);
  ASSERT_TRUE(img.ok()) << img.status().ToString();
  const uint8_t* inside = &img->rgb[3 * (50 * 200 + 100)];
  const uint8_t* outside = &img->rgb[3 * (5 * 200 + 5)];
  EXPECT_GT(inside[0], inside[1] + 50);  // magenta: red and blue over green
  EXPECT_EQ(outside[0], 128);
  EXPECT_EQ(outside[1], 128);
  auto small = DrawMaskOverlay(photo, m, 100);
  ASSERT_TRUE(small.ok());
  EXPECT_EQ(small->width, 100);
  EXPECT_EQ(small->height, 50);
  auto wrong = DrawMaskOverlay(photo, Mask(10, 10));
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.status().message().find("10x10"), std::string::npos);
}

TEST(OverlayTest, StrandsOverlayDrawsEachStrandInColour) {
  ColorImage photo(200, 100);
  std::fill(photo.rgb.begin(), photo.rgb.end(), uint8_t(100));
  Strand2d s;
  for (int i = 0; i <= 10; ++i) s.points.emplace_back(20 + 16 * i, 50);
  auto img = DrawStrandsOverlay(photo, {s});
  ASSERT_TRUE(img.ok()) << img.status().ToString();
  const uint8_t* on = &img->rgb[3 * (50 * 200 + 100)];
  const uint8_t* off = &img->rgb[3 * (10 * 200 + 100)];
  EXPECT_NE(std::max({on[0], on[1], on[2]}) - std::min({on[0], on[1], on[2]}), 0);  // coloured, not grey
  EXPECT_EQ(off[0], 70);                                                            // darkened background
  const uint8_t* root = &img->rgb[3 * (50 * 200 + 20)];
  EXPECT_GT(int(root[0]) + root[1] + root[2], 3 * 70);
  EXPECT_FALSE(DrawStrandsOverlay(ColorImage(), {s}).ok());
}

}  // namespace
}  // namespace hair::strands
