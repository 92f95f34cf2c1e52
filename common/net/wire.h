// The wire: one versioned protobuf Envelope per ZeroMQ message, large blobs as extra frames after
// it (DESIGN §4). Every receive checks size, version and parse before anything else sees it, and
// hands on the plain Message of messages.h: callers never see protobuf.
#pragma once

#include <string>
#include <string_view>
#include <vector>
#include <zmq.hpp>

#include "common/core/status.h"
#include "common/net/messages.h"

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
  Message message;
  std::vector<zmq::message_t> blobs;
  size_t envelope_bytes = 0;  // the serialised envelope's size on the wire
};

// What went wrong with a message that arrived, so the receiver can log it and reply.
struct WireError {
  std::string peer;
  Status status;
  RejectReason reason = RejectReason::kMalformed;
};

// zmq::poll that returns 0 when a signal interrupts it (a daemon's SIGTERM), instead of throwing.
int PollOrInterrupted(zmq::pollitem_t* items, size_t count, std::chrono::milliseconds timeout);

// Sends [peer] envelope [blobs...]. The envelope's version is set here.
Status Send(zmq::socket_t& socket, const std::string& peer, const Message& message, const std::vector<std::string_view>& blobs = {});
// Sends a message whose envelope is already serialised (tests of what a broken peer sends).
Status SendSerialized(zmq::socket_t& socket, const std::string& peer, const std::string& envelope_bytes,
                      const std::vector<std::string_view>& blobs = {});
// Receives one whole message (call after poll says readable). router: the first frame is a peer id.
// A malformed, oversized or wrong-version message is consumed and returned as a WireError.
std::variant<WireMessage, WireError> Receive(zmq::socket_t& socket, bool router, const WireLimits& limits);

}  // namespace hair::net
