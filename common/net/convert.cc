#include "common/net/convert.h"

#include <algorithm>

namespace hair::net {

v1::Intrinsics ToProto(const Intrinsics& k) {
  v1::Intrinsics p;
  p.set_width(uint32_t(k.width));
  p.set_height(uint32_t(k.height));
  p.set_fx(k.fx);
  p.set_fy(k.fy);
  p.set_cx(k.cx);
  p.set_cy(k.cy);
  for (double d : k.distortion) p.add_distortion(d);
  return p;
}

Intrinsics FromProto(const v1::Intrinsics& p) {
  Intrinsics k;
  k.width = int(p.width());
  k.height = int(p.height());
  k.fx = p.fx();
  k.fy = p.fy();
  k.cx = p.cx();
  k.cy = p.cy();
  for (int i = 0; i < std::min(5, p.distortion_size()); ++i) k.distortion[size_t(i)] = p.distortion(i);
  return k;
}

const char* DeviceKindName(v1::DeviceKind k) {
  switch (k) {
    case v1::DEVICE_KIND_DEPTH: return "depth";
    case v1::DEVICE_KIND_KINECT_RGB: return "kinect_rgb";
    case v1::DEVICE_KIND_DSLR: return "dslr";
    case v1::DEVICE_KIND_IR: return "ir";
    default: return "unknown";
  }
}

}  // namespace hair::net
