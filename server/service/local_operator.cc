#include "server/service/local_operator.h"

#include <algorithm>
#include <chrono>

namespace hair::service {
namespace {
constexpr const char* kLocalPeerPrefix = "local-operator:";
}

bool LocalOperatorQueue::IsLocalPeer(const std::string& peer) { return peer.starts_with(kLocalPeerPrefix); }

Result<net::Payload> LocalOperatorQueue::Ask(net::Payload request, int timeout_ms) {
  std::unique_lock lock(mu_);
  const uint64_t id = ++counter_;
  const std::string peer = kLocalPeerPrefix + std::to_string(id);
  waiting_[peer];
  queue_.push_back({peer, id, std::move(request)});
  const bool got = answered_.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&] { return waiting_[peer].has_value(); });
  std::optional<net::Payload> reply = std::move(waiting_[peer]);
  waiting_.erase(peer);
  if (got) return std::move(*reply);
  // Withdraw a request the serving thread has not taken yet, so that nothing acts on a request
  // whose asker has given up; one already taken (a capture waiting for its time) may still run.
  const auto queued = std::find_if(queue_.begin(), queue_.end(), [&](const Request& r) { return r.peer == peer; });
  const bool withdrawn = queued != queue_.end();
  if (withdrawn) queue_.erase(queued);
  return Status(StatusCode::kUnavailable,
                "no reply from the server's operator service within " + std::to_string(timeout_ms) + " ms" +
                    (withdrawn ? "; the request was withdrawn before it was taken (is hair-server serving?)"
                               : "; the request was taken and may still be carried out"));
}

std::vector<LocalOperatorQueue::Request> LocalOperatorQueue::Take() {
  std::lock_guard lock(mu_);
  std::vector<Request> out(std::make_move_iterator(queue_.begin()), std::make_move_iterator(queue_.end()));
  queue_.clear();
  return out;
}

void LocalOperatorQueue::Answer(const std::string& peer, net::Payload reply) {
  {
    std::lock_guard lock(mu_);
    auto it = waiting_.find(peer);
    if (it == waiting_.end()) return;
    it->second = std::move(reply);
  }
  answered_.notify_all();
}

}  // namespace hair::service
