#include "common/net/wire.h"

#include "common/net/convert.h"

namespace hair::net {

int PollOrInterrupted(zmq::pollitem_t* items, size_t count, std::chrono::milliseconds timeout) {
  try {
    return zmq::poll(items, count, timeout);
  } catch (const zmq::error_t& e) {
    if (e.num() == EINTR) return 0;
    throw;
  }
}

Status Send(zmq::socket_t& socket, const std::string& peer, const Message& message, const std::vector<std::string_view>& blobs) {
  v1::Envelope envelope = ToProto(message);
  envelope.set_version(v1::PROTOCOL_VERSION_1);
  std::string bytes;
  if (!envelope.SerializeToString(&bytes)) return Internal("cannot serialise a " + std::string(PayloadName(message.payload)) + " envelope");
  return SendSerialized(socket, peer, bytes, blobs);
}

Status SendSerialized(zmq::socket_t& socket, const std::string& peer, const std::string& bytes, const std::vector<std::string_view>& blobs) {
  // A send that would block (the peer's queue is at its high-water mark) comes back empty, not
  // as an exception: the message was not queued, and the caller must hear so.
  const Status full(StatusCode::kUnavailable, "send would block: the peer's queue is full; message dropped");
  try {
    if (!peer.empty() && !socket.send(zmq::buffer(peer), zmq::send_flags::sndmore | zmq::send_flags::dontwait)) return full;
    if (!socket.send(zmq::buffer(bytes), (blobs.empty() ? zmq::send_flags::none : zmq::send_flags::sndmore) | zmq::send_flags::dontwait)) return full;
    for (size_t i = 0; i < blobs.size(); ++i)
      if (!socket.send(zmq::buffer(blobs[i].data(), blobs[i].size()),
                       (i + 1 < blobs.size() ? zmq::send_flags::sndmore : zmq::send_flags::none) | zmq::send_flags::dontwait))
        return full;
  } catch (const zmq::error_t& e) {
    return Status(StatusCode::kUnavailable, std::string("send failed: ") + e.what());
  }
  return Status::Ok();
}

std::variant<WireMessage, WireError> Receive(zmq::socket_t& socket, bool router, const WireLimits& limits) {
  std::vector<zmq::message_t> frames;
  size_t total = 0;
  try {
    do {
      zmq::message_t m;
      if (!socket.recv(m, zmq::recv_flags::dontwait)) break;
      total += m.size();
      // Past the limits the rest of the message is read and dropped, never kept.
      if (total <= limits.max_message_bytes && frames.size() <= limits.max_blobs + 2)
        frames.push_back(std::move(m));
      else
        frames.emplace_back();
    } while (socket.get(zmq::sockopt::rcvmore));
  } catch (const zmq::error_t& e) {
    return WireError{"", Status(StatusCode::kUnavailable, std::string("receive failed: ") + e.what())};
  }
  WireError err;
  size_t first = 0;
  if (router) {
    if (frames.empty()) return WireError{"", DataLoss("empty message")};
    err.peer = frames[0].to_string();
    first = 1;
  }
  if (frames.size() <= first) {
    err.status = DataLoss("message without an envelope");
    return err;
  }
  if (total > limits.max_message_bytes || frames.size() - first - 1 > limits.max_blobs) {
    err.status =
        InvalidArgument("message of " + std::to_string(total) + " bytes in " + std::to_string(frames.size() - first) + " frames is over the limit (" +
                        std::to_string(limits.max_message_bytes) + " bytes, " + std::to_string(limits.max_blobs) + " blobs); dropped");
    err.reason = RejectReason::kTooLarge;
    return err;
  }
  const zmq::message_t& env = frames[first];
  if (env.size() > limits.max_envelope_bytes) {
    err.status = InvalidArgument("envelope of " + std::to_string(env.size()) + " bytes is over the " + std::to_string(limits.max_envelope_bytes) +
                                 "-byte limit; dropped");
    err.reason = RejectReason::kTooLarge;
    return err;
  }
  v1::Envelope envelope;
  if (!envelope.ParseFromArray(env.data(), int(env.size()))) {
    err.status = DataLoss("envelope does not parse as hair.v1.Envelope (" + std::to_string(env.size()) + " bytes)");
    return err;
  }
  if (envelope.version() != v1::PROTOCOL_VERSION_1) {
    err.status = InvalidArgument("protocol version " + std::to_string(int(envelope.version())) + ", this build speaks 1");
    err.reason = RejectReason::kVersionMismatch;
    return err;
  }
  auto message = FromProto(envelope);
  if (!message.ok()) {
    err.status = message.status();
    return err;
  }
  WireMessage msg;
  msg.peer = err.peer;
  msg.message = std::move(*message);
  msg.envelope_bytes = env.size();
  for (size_t i = first + 1; i < frames.size(); ++i) msg.blobs.push_back(std::move(frames[i]));
  return msg;
}

}  // namespace hair::net
