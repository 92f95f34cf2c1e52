// The wire over a real ZeroMQ socket pair: limits, versions and garbage are caught on receive.
#include "common/net/wire.h"

#include <gtest/gtest.h>

#include "common/net/convert.h"

namespace hair::net {
namespace {

class Wire : public ::testing::Test {
 protected:
  void SetUp() override {
    router_.bind("inproc://wire-test");
    dealer_.connect("inproc://wire-test");
  }
  std::variant<WireMessage, WireError> Next(const WireLimits& limits = {}) {
    zmq::pollitem_t items[] = {{router_.handle(), 0, ZMQ_POLLIN, 0}};
    zmq::poll(items, 1, std::chrono::milliseconds(2000));
    return Receive(router_, true, limits);
  }
  zmq::context_t ctx_{1};
  zmq::socket_t router_{ctx_, zmq::socket_type::router};
  zmq::socket_t dealer_{ctx_, zmq::socket_type::dealer};
};

TEST_F(Wire, EnvelopeAndBlobsArrive) {
  Heartbeat beat;
  beat.station_id = 3;
  Message e{7, 0, beat};
  std::string blob(1000, 'x');
  ASSERT_TRUE(Send(dealer_, "", e, {blob, "yz"}).ok());
  auto r = Next();
  ASSERT_TRUE(std::holds_alternative<WireMessage>(r)) << std::get<WireError>(r).status.ToString();
  auto& m = std::get<WireMessage>(r);
  EXPECT_FALSE(m.peer.empty());
  EXPECT_EQ(m.message, e);
  EXPECT_GT(m.envelope_bytes, 0u);
  ASSERT_EQ(m.blobs.size(), 2u);
  EXPECT_EQ(m.blobs[0].size(), 1000u);
}

TEST_F(Wire, OversizedMessagesAreDroppedWithAReason) {
  Heartbeat beat;
  beat.station_id = 1;
  Message e{1, 0, beat};
  std::string blob(5000, 'x');
  ASSERT_TRUE(Send(dealer_, "", e, {blob}).ok());
  WireLimits small;
  small.max_message_bytes = 2000;
  auto r = Next(small);
  ASSERT_TRUE(std::holds_alternative<WireError>(r));
  EXPECT_EQ(std::get<WireError>(r).reason, RejectReason::kTooLarge);
  EXPECT_NE(std::get<WireError>(r).status.message().find("over the limit"), std::string::npos);
}

TEST_F(Wire, WrongVersionAndGarbageAreRefused) {
  v1::Envelope e;
  e.set_version(v1::PROTOCOL_VERSION_UNSPECIFIED);
  e.mutable_heartbeat();
  std::string bytes = e.SerializeAsString();
  dealer_.send(zmq::buffer(bytes));
  auto r = Next();
  ASSERT_TRUE(std::holds_alternative<WireError>(r));
  EXPECT_EQ(std::get<WireError>(r).reason, RejectReason::kVersionMismatch);

  dealer_.send(zmq::str_buffer("\\xff\\xff not protobuf"));
  auto g = Next();
  ASSERT_TRUE(std::holds_alternative<WireError>(g));
  EXPECT_EQ(std::get<WireError>(g).reason, RejectReason::kMalformed);
  EXPECT_FALSE(std::get<WireError>(g).peer.empty());  // so the server can reply
}

TEST_F(Wire, AnEnvelopeWithoutAPayloadIsMalformed) {
  v1::Envelope e;
  e.set_version(v1::PROTOCOL_VERSION_1);
  ASSERT_TRUE(SendSerialized(dealer_, "", e.SerializeAsString()).ok());
  auto r = Next();
  ASSERT_TRUE(std::holds_alternative<WireError>(r));
  EXPECT_EQ(std::get<WireError>(r).reason, RejectReason::kMalformed);
  EXPECT_NE(std::get<WireError>(r).status.message().find("no payload"), std::string::npos) << std::get<WireError>(r).status.message();
}

}  // namespace
}  // namespace hair::net
