// Protobuf <-> plain types. Conversions happen here only; past this point code sees plain structs.
#pragma once

#include "common/core/types.h"
#include "hair/v1/common.pb.h"

namespace hair::net {

v1::Intrinsics ToProto(const Intrinsics& k);
Intrinsics FromProto(const v1::Intrinsics& p);
// "depth", "kinect_rgb", "dslr", "ir" (the names device.json uses).
const char* DeviceKindName(v1::DeviceKind kind);

}  // namespace hair::net
