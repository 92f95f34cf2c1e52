// The wire: one versioned protobuf Envelope per ZeroMQ message, large blobs as extra frames after
// it (DESIGN §4). Every receive checks size, version and parse before anything else sees it.
#pragma once

#include <string>
#include <string_view>
#include <vector>
#include <zmq.hpp>

#include "common/core/status.h"
#include "hair/v1/envelope.pb.h"

namespace hair::net {

struct WireLimits {
  // The envelope frame itself, bytes.
  size_t max_envelope_bytes = 1 << 20;
  // All frames of one message together, bytes (a 4752x3168 JPEG plus depth and RGB fit well).
  size_t max_message_bytes = 64u << 20;
  size_t max_blobs = 16;
};

struct WireMessage {
  std::string peer;  // ROUTER routing id; empty on DEALER sockets
  v1::Envelope envelope;
  std::vector<zmq::message_t> blobs;
};

// What went wrong with a message that arrived, so the receiver can log it and reply.
struct WireError {
  std::string peer;
  Status status;
  v1::Reject::Reason reason = v1::Reject::REASON_MALFORMED;
};

// zmq::poll that returns 0 when a signal interrupts it (a daemon's SIGTERM), instead of throwing.
int PollOrInterrupted(zmq::pollitem_t* items, size_t count, std::chrono::milliseconds timeout);

// Sends [peer] envelope [blobs...]. The envelope's version is set here.
Status Send(zmq::socket_t& socket, const std::string& peer, v1::Envelope envelope, const std::vector<std::string_view>& blobs = {});
// Receives one whole message (call after poll says readable). router: the first frame is a peer id.
// A malformed, oversized or wrong-version message is consumed and returned as a WireError.
std::variant<WireMessage, WireError> Receive(zmq::socket_t& socket, bool router, const WireLimits& limits);

}  // namespace hair::net
