// Helpers the hair segmentations (segmentation.cc, segmentation_thesis.cc) and their priors
// (segmentation_priors.cc) share. A private
// header of the strands library: only its .cc files include it, so OpenCV stays out of the
// public headers.
#pragma once

#include <opencv2/core.hpp>

#include <string>

#include "common/core/status.h"
#include "common/core/types.h"
#include "server/hair/types.h"

namespace hair::strands::internal {

// "(x, y) WxH", for messages.
std::string BoxText(const PixelBox& b);

// An error naming `who` when the photo is empty or its pixels do not match its size.
Status CheckPhoto(const char* who, const ColorImage& photo);

// The photo's pixels as an RGB cv::Mat, without a copy.
cv::Mat Wrap(const ColorImage& photo);

// b clipped to a w x h image (empty when they do not overlap).
PixelBox Intersect(const PixelBox& b, int w, int h);

inline cv::Rect ToRect(const PixelBox& b) { return {b.x, b.y, b.width, b.height}; }

// The working-resolution mask `small` (0/255) of the part `part` of a photo, back at the photo's
// size: blurred by sigma_px, resized linearly and thresholded at one half.
Mask ToPhotoMask(const cv::Mat& small, const PixelBox& part, int width, int height, double sigma_px);

size_t CountNonZero(const Mask& m);

// The largest 8-connected part of a 0/255 image, and parts at least min_share of it.
cv::Mat LargestParts(const cv::Mat& binary, double min_share, int* largest_area);

// Structure-tensor coherence (l1 - l2) / (l1 + l2) and energy sqrt(l1 + l2) of a grey image
// (CV_32F each): Sobel after a Gaussian of gradient_sigma, the tensor smoothed by a box of the
// standard deviation tensor_sigma.
void OrientedTexture(const cv::Mat& grey8, double gradient_sigma, double tensor_sigma, cv::Mat* coherence, cv::Mat* energy);

}  // namespace hair::strands::internal
