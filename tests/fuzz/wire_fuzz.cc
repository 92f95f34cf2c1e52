// Fuzz target: the wire (common/net/wire.h, convert.h) as both daemons receive it, over real
// ZeroMQ sockets: a station's or operator's message arriving at the server's ROUTER, or the
// server's arriving at a node's DEALER; then what the server does first with a capture result's
// blobs (the depth codec, server/service/capture_session.cc).
//
// Input: one byte (bit 0: 0 to the server, 1 to a node), then frames, each a little-endian u16
// length and its bytes (the last one cut to what is left): the envelope, then the blobs.
#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/stubs/logging.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>
#include <zmq.hpp>

#include "common/codec/depth_codec.h"
#include "common/net/convert.h"
#include "common/net/wire.h"
#include "tests/fuzz/fuzz_support.h"

namespace {

using namespace hair;

// The server's station ROUTER with a station's DEALER, and a node's DEALER with the server's end.
struct Sockets {
  zmq::context_t context{1};
  zmq::socket_t server{context, zmq::socket_type::router};
  zmq::socket_t station{context, zmq::socket_type::dealer};
  zmq::socket_t node{context, zmq::socket_type::dealer};
  zmq::socket_t server_to_node{context, zmq::socket_type::dealer};
  Sockets() {
    // Protobuf logs every string field that is not UTF-8; the receiver reports the parse itself.
    google::protobuf::SetLogHandler(nullptr);
    server.bind("inproc://fuzz-server");
    station.connect("inproc://fuzz-server");
    node.bind("inproc://fuzz-node");
    server_to_node.connect("inproc://fuzz-node");
  }
};

// Limits small enough for the fuzzer's inputs to cross them.
constexpr net::WireLimits kLimits{.max_envelope_bytes = 2048, .max_message_bytes = 8192, .max_blobs = 4};

std::string Deterministic(const v1::Envelope& envelope) {
  std::string out;
  {
    google::protobuf::io::StringOutputStream stream(&out);
    google::protobuf::io::CodedOutputStream coded(&stream);
    coded.SetSerializationDeterministic(true);
    HAIR_FUZZ_CHECK(envelope.SerializeToCodedStream(&coded), "an envelope ToProto built does not serialise");
  }
  return out;
}

// What the server's capture handler and session writer do with a result's depth blob.
void DecodeResultBlobs(const net::CaptureResult& r, const std::vector<zmq::message_t>& blobs) {
  if (r.blobs.size() != blobs.size()) return;  // the coordinator marks the station missing
  for (size_t i = 0; i < blobs.size(); ++i) {
    const net::BlobInfo& b = r.blobs[i];
    if (b.name != "depth" || b.depth_codec != net::DepthCodec::kHairLossless) continue;
    if (!(r.depth_unit_m >= 1e-5 && r.depth_unit_m <= 1e-2)) continue;
    auto depth = DecodeDepthLossless({static_cast<const uint8_t*>(blobs[i].data()), blobs[i].size()}, r.depth_unit_m);
    if (depth.ok()) HAIR_FUZZ_CHECK(depth->data.size() == size_t(depth->width) * size_t(depth->height), "depth blob size");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static auto owned = std::make_unique<Sockets>();
  Sockets& sockets = *owned;
  if (size < 1) return 0;
  const bool to_node = data[0] & 1;
  const std::vector<std::string> frames = fuzz::SplitFrames(data + 1, size - 1, 12);
  if (frames.empty()) return 0;
  std::vector<std::string_view> blobs(frames.begin() + 1, frames.end());
  zmq::socket_t& sender = to_node ? sockets.server_to_node : sockets.station;
  zmq::socket_t& receiver = to_node ? sockets.node : sockets.server;
  const Status sent = net::SendSerialized(sender, "", frames[0], blobs);
  HAIR_FUZZ_CHECK(sent.ok(), "inproc send failed: " + sent.ToString());
  // libFuzzer's timeout alarm (SIGALRM, every few seconds) interrupts the poll, which then
  // returns 0: poll again until the message is there or 5 s have passed. (Read as a lost message,
  // this was the "did not arrive" of the first campaigns, about once every two minutes.)
  zmq::pollitem_t item{receiver.handle(), 0, ZMQ_POLLIN, 0};
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  int ready = 0;
  while (ready != 1 && std::chrono::steady_clock::now() < until) ready = net::PollOrInterrupted(&item, 1, std::chrono::milliseconds(100));
  HAIR_FUZZ_CHECK(ready == 1, "an inproc message sent did not arrive within 5 s");

  auto received = net::Receive(receiver, !to_node, kLimits);
  if (auto* err = std::get_if<net::WireError>(&received)) {
    HAIR_FUZZ_CHECK(!err->status.ok() && !err->status.message().empty(), "a wire error without a message");
    return 0;
  }
  auto& wire = std::get<net::WireMessage>(received);
  HAIR_FUZZ_CHECK(wire.envelope_bytes == frames[0].size(), "envelope size");
  HAIR_FUZZ_CHECK(wire.blobs.size() == blobs.size(), "blob count");
  HAIR_FUZZ_CHECK(std::string(net::PayloadName(wire.message.payload)) != "none", "a message without a payload was accepted");
  // A message that was accepted reads back the same after the sender's own conversion.
  v1::Envelope first = net::ToProto(wire.message);
  first.set_version(v1::PROTOCOL_VERSION_1);
  auto again = net::FromProto(first);
  HAIR_FUZZ_CHECK(again.ok(), again.status().ToString());
  v1::Envelope second = net::ToProto(*again);
  second.set_version(v1::PROTOCOL_VERSION_1);
  HAIR_FUZZ_CHECK(Deterministic(first) == Deterministic(second), "message changed on a second conversion");
  if (auto* result = std::get_if<net::CaptureResult>(&wire.message.payload)) DecodeResultBlobs(*result, wire.blobs);
  return 0;
}
