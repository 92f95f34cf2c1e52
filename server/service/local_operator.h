// Operator requests from front ends inside hair-server (the web console, server/web): they reach
// the serving thread's OperatorApi, the handlers hairctl's requests reach over the operator
// socket, so both front ends share one code path. Any thread asks; the serving thread takes the
// requests, answers them now or (a capture) when the capture is due.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/net/messages.h"

namespace hair::service {

class LocalOperatorQueue {
 public:
  struct Request {
    std::string peer;  // the name the request goes by in the operator API ("local-operator:N")
    uint64_t message_id = 0;
    net::Payload payload;
  };

  // Any thread: queues the request and waits up to timeout_ms for its reply (which may be an
  // ErrorReply; OperatorClient turns that into an error). No reply in time is kUnavailable, and
  // the request is withdrawn if the serving thread has not taken it yet (the message says which).
  Result<net::Payload> Ask(net::Payload request, int timeout_ms);
  // The serving thread: the requests queued since the last call, oldest first.
  std::vector<Request> Take();
  // The serving thread: the reply to the request from peer; one nobody waits for is dropped.
  void Answer(const std::string& peer, net::Payload reply);
  // Whether a peer name is one of this queue's (and not a ZeroMQ routing id).
  static bool IsLocalPeer(const std::string& peer);

 private:
  std::mutex mu_;
  std::condition_variable answered_;
  uint64_t counter_ = 0;
  std::deque<Request> queue_;
  std::map<std::string, std::optional<net::Payload>> waiting_;  // peer -> its reply, once there
};

}  // namespace hair::service
