// A real CaptureServer on loopback ports, serving on its own thread, for the tests of the actor
// and of the operator client; and a station that speaks the wire by hand.
#pragma once

#include <gtest/gtest.h>

#include <atomic>
#include <memory>
#include <thread>

#include "common/net/wire.h"
#include "server/service/capture_server.h"
#include "tests/support/test_data.h"

namespace hair::service {

class LiveServer {
 public:
  explicit LiveServer(CaptureServerOptions o = {}) {
    o.station_endpoint = "tcp://127.0.0.1:*";
    o.operator_endpoint = "tcp://127.0.0.1:*";
    o.insecure = true;
    o.session_root = dir_.path() / "sessions";
    o.calibration_root = dir_.path() / "calibrations";
    server_ = std::make_unique<CaptureServer>(o);
    bound_ = server_->Bind();
    if (bound_.ok()) thread_ = std::thread([this] { server_->Run(stop_); });
  }
  ~LiveServer() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  const Status& bound() const { return bound_; }
  std::string stations() const { return server_->bound_station_endpoint(); }
  std::string operators() const { return server_->bound_operator_endpoint(); }
  std::filesystem::path session_root() const { return dir_.path() / "sessions"; }
  CaptureServer& server() { return *server_; }

 private:
  testing::ScopedTempDir dir_{"hair-live-server"};
  std::unique_ptr<CaptureServer> server_;
  Status bound_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// A station's DEALER socket, sending and receiving plain messages.
class HandStation {
 public:
  explicit HandStation(const std::string& endpoint) {
    socket_.set(zmq::sockopt::linger, 0);
    socket_.connect(endpoint);
  }
  void Send(net::Payload p, const std::vector<std::string_view>& blobs = {}) {
    ASSERT_TRUE(net::Send(socket_, "", net::Message{++id_, 0, std::move(p)}, blobs).ok());
  }
  // The next message within 3 s, or an empty message (monostate payload).
  net::Message Next() {
    zmq::pollitem_t items[] = {{socket_.handle(), 0, ZMQ_POLLIN, 0}};
    zmq::poll(items, 1, std::chrono::milliseconds(3000));
    if (!(items[0].revents & ZMQ_POLLIN)) return {};
    auto r = net::Receive(socket_, false, {});
    if (auto* m = std::get_if<net::WireMessage>(&r)) return m->message;
    return {};
  }
  // Hello, answered by Welcome.
  bool Register(int station_id, const std::string& host) {
    net::Hello h;
    h.station_id = station_id;
    h.hostname = host;
    Send(h);
    return std::holds_alternative<net::Welcome>(Next().payload);
  }

 private:
  zmq::context_t ctx_{1};
  zmq::socket_t socket_{ctx_, zmq::socket_type::dealer};
  uint64_t id_ = 0;
};

}  // namespace hair::service
