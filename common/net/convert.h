// Protobuf <-> plain messages: the one place that maps hair.v1 to the structs of messages.h.
// Past the wire, code sees plain structs only (STYLE: Services).
#pragma once

#include "common/core/status.h"
#include "common/net/messages.h"
#include "hair/v1/envelope.pb.h"

namespace hair::net {

v1::Intrinsics ToProto(const Intrinsics& k);
Intrinsics FromProto(const v1::Intrinsics& p);

// The envelope of a message; its version is left for the wire to set.
v1::Envelope ToProto(const Message& message);
// The message an envelope carries. An envelope without a payload, or one whose fields are out of
// range (a station id past 2^31), is an error that says which.
Result<Message> FromProto(const v1::Envelope& envelope);

}  // namespace hair::net
