// The capture network's security against a real hair-server process on CURVE keys made by
// hair-keys: who may connect to which endpoint, what an oversized message meets, and that names
// from the operator cannot leave the server's stores. Peers are hairctl, and hand-made DEALER
// sockets that speak the wire through common/net as hair-node does.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <optional>
#include <string>
#include <thread>
#include <zmq.hpp>

#include "common/io/file_util.h"
#include "common/io/session_store.h"
#include "common/net/curve.h"
#include "common/net/wire.h"
#include "tests/integration/child_process.h"
#include "tests/integration/rig_operator.h"
#include "tests/integration/run_tool.h"
#include "tests/support/free_port.h"
#include "tests/support/test_time.h"

namespace hair {
namespace {

using nlohmann::json;
using testing::ChildProcess;
using testing::RunTool;
namespace fs = std::filesystem;

// A DEALER with a CURVE key pair (a .key file) that trusts a server public key (a .pub file).
class CurvePeer {
 public:
  CurvePeer(const std::string& endpoint, const fs::path& key_file, const fs::path& server_pub) {
    auto mine = net::ReadCurveKeyFile(key_file);
    auto server = net::ReadCurveKeyFile(server_pub);
    EXPECT_TRUE(mine.ok() && server.ok()) << key_file << ", " << server_pub;
    socket_.set(zmq::sockopt::linger, 0);
    if (mine.ok() && server.ok()) net::MakeCurveClient(socket_, *mine, server->public_z85);
    socket_.connect(endpoint);
  }
  void Send(net::Payload p, const std::vector<std::string_view>& blobs = {}) {
    EXPECT_TRUE(net::Send(socket_, "", net::Message{++id_, 0, std::move(p)}, blobs).ok());
  }
  // A send from a peer whose handshake the server refuses: once libzmq has dropped the refused
  // connection the socket has no pipe to queue the message on, and the send fails at once (seen
  // under ASan); before that the message is queued and never delivered. Either way nothing
  // reaches the server, which is what the test checks.
  void SendFromRefused(net::Payload p) { (void)net::Send(socket_, "", net::Message{++id_, 0, std::move(p)}); }
  // One raw frame, as an envelope that nobody parsed.
  void SendRaw(const std::string& frame) { socket_.send(zmq::buffer(frame), zmq::send_flags::dontwait); }
  // The next message within timeout_ms, or none.
  std::optional<net::Message> Next(int timeout_ms) {
    zmq::pollitem_t items[] = {{socket_.handle(), 0, ZMQ_POLLIN, 0}};
    zmq::poll(items, 1, std::chrono::milliseconds(timeout_ms));
    if (!(items[0].revents & ZMQ_POLLIN)) return std::nullopt;
    auto r = net::Receive(socket_, false, {});
    if (auto* m = std::get_if<net::WireMessage>(&r)) return m->message;
    return std::nullopt;
  }

 private:
  zmq::context_t ctx_{1};
  zmq::socket_t socket_{ctx_, zmq::socket_type::dealer};
  uint64_t id_ = 0;
};

net::Hello StationHello(int id) {
  net::Hello h;
  h.station_id = id;
  h.hostname = "security-test";
  return h;
}

class Security : public ::testing::Test {
 protected:
  void SetUp() override {
    keys_ = tmp_.path() / "keys";
    ASSERT_EQ(RunTool("server/tools/hair-keys", "rig --out " + keys_.string() + " --stations 4 --operators 1").exit_code, 0);
    // A key pair no authorized_keys folder lists, and another server's key pair.
    ASSERT_EQ(RunTool("server/tools/hair-keys", "generate --out " + (keys_ / "stranger").string() + " --name stranger").exit_code, 0);
    ASSERT_EQ(RunTool("server/tools/hair-keys", "generate --out " + (keys_ / "other").string() + " --name other-server").exit_code, 0);
    int base = hair::testing::FreeTcpPorts(2);
    stations_ = "tcp://127.0.0.1:" + std::to_string(base);
    operators_ = "tcp://127.0.0.1:" + std::to_string(base + 1);
    sessions_ = tmp_.path() / "sessions";
    fs::create_directories(sessions_);
    server_ = std::make_unique<ChildProcess>(testing::BuiltTool("server/tools/hair-server").string(),
                                             std::vector<std::string>{"--keys", keys_.string(), "--stations", stations_, "--operators", operators_,
                                                                      "--sessions", sessions_.string(), "--calibrations",
                                                                      (tmp_.path() / "calibrations").string()},
                                             (tmp_.path() / "server.log").string());
    // Up once it answers the operator.
    for (int i = 0; i < testing::StretchedCount(100) && !Ctl("--timeout-ms " + testing::StretchedMsArg(500) + " status").value("ok", false); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  json Ctl(const std::string& args, int* code = nullptr, const std::string& key = "", const std::string& server_pub = "") {
    const std::string k = key.empty() ? (keys_ / "operators" / "operator-1.key").string() : key;
    const std::string s = server_pub.empty() ? (keys_ / "server.pub").string() : server_pub;
    auto r = RunTool("server/tools/hairctl", "--server " + operators_ + " --key " + k + " --server-key " + s + " --json " + args, true);
    if (code) *code = r.exit_code;
    last_out_ = r.out;
    const size_t brace = r.out.find('{');
    return brace == std::string::npos ? json() : json::parse(r.out.substr(brace), nullptr, false);
  }
  size_t StationsListed() {
    json st = Ctl("--timeout-ms " + testing::StretchedMsArg(2000) + " status");
    return st.contains("stations") ? st["stations"].size() : 0;
  }

  testing::ScopedTempDir tmp_{"hair-security"};
  fs::path keys_, sessions_;
  std::string stations_, operators_, last_out_;
  std::unique_ptr<ChildProcess> server_;
};

TEST_F(Security, TheStationEndpointAdmitsOnlyListedStationKeysThatKnowTheServersKey) {
  // The control: a listed station key with the server's key is welcomed.
  CurvePeer listed(stations_, keys_ / "stations" / "station-1.key", keys_ / "server.pub");
  listed.Send(StationHello(1));
  auto welcome = listed.Next(5000);
  ASSERT_TRUE(welcome && std::holds_alternative<net::Welcome>(welcome->payload)) << server_->Log();

  // An unknown key, an operator's key, and a listed station key that trusts another server's key.
  CurvePeer stranger(stations_, keys_ / "stranger" / "stranger.key", keys_ / "server.pub");
  CurvePeer operator_key(stations_, keys_ / "operators" / "operator-1.key", keys_ / "server.pub");
  CurvePeer wrong_server(stations_, keys_ / "stations" / "station-2.key", keys_ / "other" / "other-server.pub");
  stranger.SendFromRefused(StationHello(2));
  operator_key.SendFromRefused(StationHello(3));
  wrong_server.SendFromRefused(StationHello(2));
  EXPECT_FALSE(stranger.Next(2000)) << "an unknown key got an answer";
  EXPECT_FALSE(operator_key.Next(500)) << "an operator key got an answer on the station endpoint";
  EXPECT_FALSE(wrong_server.Next(500)) << "a peer with the wrong server key got an answer";
  EXPECT_EQ(StationsListed(), 1u) << "only station 1 registered";
  const std::string log = server_->Log();
  const std::string stranger_pub = *ReadFileText(keys_ / "stranger" / "stranger.pub");
  EXPECT_NE(log.find("refused key " + stranger_pub.substr(0, 40)), std::string::npos) << log;
  EXPECT_NE(log.find("on the stations endpoint"), std::string::npos) << log;
}

TEST_F(Security, TheOperatorEndpointRefusesUnknownKeysStationKeysAndAWrongServerKey) {
  int code = -1;
  EXPECT_TRUE(Ctl("--timeout-ms " + testing::StretchedMsArg(3000) + " status", &code).value("ok", false)) << last_out_;
  EXPECT_EQ(code, 0);
  // hairctl exits 2 when the server does not answer within its timeout: the handshake was refused.
  Ctl("--timeout-ms 1500 status", &code, (keys_ / "stranger" / "stranger.key").string());
  EXPECT_EQ(code, 2) << last_out_;
  Ctl("--timeout-ms 1500 sessions", &code, (keys_ / "stations" / "station-1.key").string());
  EXPECT_EQ(code, 2) << "a station key issued an operator command: " << last_out_;
  Ctl("--timeout-ms 1500 sessions", &code, "", (keys_ / "other" / "other-server.pub").string());
  EXPECT_EQ(code, 2) << last_out_;
  EXPECT_NE(server_->Log().find("on the operators endpoint"), std::string::npos) << server_->Log();
  EXPECT_TRUE(ListSessions(sessions_).empty());
}

// The envelope limit (1 MiB) and the message limit (64 MiB) are checked before protobuf sees a
// byte: a garbage envelope over the limit is refused as too large, not as malformed.
TEST_F(Security, AnOversizedMessageIsDroppedBeforeItIsParsedAndTheServerCarriesOn) {
  CurvePeer op(operators_, keys_ / "operators" / "operator-1.key", keys_ / "server.pub");
  auto reason_of = [](const std::optional<net::Message>& m) {
    return m && std::holds_alternative<net::Reject>(m->payload) ? std::get<net::Reject>(m->payload) : net::Reject{};
  };
  op.SendRaw(std::string(2u << 20, '\xff'));
  net::Reject big_envelope = reason_of(op.Next(5000));
  EXPECT_EQ(big_envelope.reason, net::RejectReason::kTooLarge) << big_envelope.message;
  EXPECT_NE(big_envelope.message.find("over the 1048576"), std::string::npos) << big_envelope.message;
  op.SendRaw(std::string(1000, '\xff'));
  EXPECT_EQ(reason_of(op.Next(5000)).reason, net::RejectReason::kMalformed) << "the same bytes under the limit are parsed, and refused";

  const std::string blob(40u << 20, 'x');
  op.Send(net::ListSessionsRequest{}, {blob, blob});
  net::Reject big_message = reason_of(op.Next(10000));
  EXPECT_EQ(big_message.reason, net::RejectReason::kTooLarge) << big_message.message;
  EXPECT_NE(big_message.message.find("over the limit"), std::string::npos) << big_message.message;

  CurvePeer station(stations_, keys_ / "stations" / "station-1.key", keys_ / "server.pub");
  station.Send(StationHello(1), {blob, blob});
  EXPECT_EQ(reason_of(station.Next(10000)).reason, net::RejectReason::kTooLarge);
  EXPECT_EQ(StationsListed(), 0u) << "the oversized hello registered nobody";

  // One frame larger than a whole message may be: ZeroMQ drops the peer on the frame's header,
  // before reading it (no reply, where frames under the limit got TOO_LARGE above).
  CurvePeer huge(operators_, keys_ / "operators" / "operator-1.key", keys_ / "server.pub");
  huge.Send(net::ListSessionsRequest{}, {std::string(80u << 20, 'x')});
  EXPECT_FALSE(huge.Next(3000).has_value()) << "an 80 MiB frame is never read, so never answered";

  int code = -1;
  EXPECT_TRUE(Ctl("--timeout-ms " + testing::StretchedMsArg(3000) + " status", &code).value("ok", false)) << "the server carries on: " << last_out_;
  EXPECT_TRUE(server_->Running());
  EXPECT_NE(server_->Log().find("message dropped"), std::string::npos) << server_->Log();
}

// Labels, session names, rig names and calibration outputs from hairctl: "..", absolute paths and
// symlinks planted in the store are refused with what was expected, and nothing is written
// outside the stores.
TEST_F(Security, NamesFromTheOperatorCannotLeaveTheStores) {
  // A hair session outside the store, and a symlink to it inside.
  auto w = SessionWriter::Begin(tmp_.path() / "elsewhere", "20261216T000000Z-away");
  ASSERT_TRUE(w.ok());
  SessionManifest m;
  m.label = "away";
  ASSERT_TRUE(w->Commit(m).ok());
  fs::create_directory_symlink(tmp_.path() / "elsewhere" / "20261216T000000Z-away", sessions_ / "20261216T000000Z-linked");
  // A hair session and a calibration session that are in the store.
  for (const std::string kind : {"CAPTURE_KIND_HAIR", "CAPTURE_KIND_CALIBRATION"}) {
    auto in = SessionWriter::Begin(sessions_, kind == "CAPTURE_KIND_HAIR" ? "20261216T000100Z-head" : "20261216T000200Z-board");
    ASSERT_TRUE(in.ok());
    SessionManifest s;
    s.kind = kind;
    ASSERT_TRUE(in->Commit(s).ok());
  }
  fs::create_directories(tmp_.path() / "calibrations");
  ASSERT_TRUE(WriteFileAtomic(tmp_.path() / "calibrations" / "rig-a.yaml", std::string("stations: []\n")).ok());
  const auto before = std::distance(fs::recursive_directory_iterator(tmp_.path()), fs::recursive_directory_iterator());

  struct Case {
    std::string args, expected;
  };
  for (const Case& c : std::vector<Case>{
           {"capture --label ../../escape --frames 1 --no-dslr", "use letters, digits, '.', '_' and '-' only"},
           {"capture --label /tmp/escape --frames 1 --no-dslr", "use letters, digits, '.', '_' and '-' only"},
           {"reconstruct --no-wait ../../etc", "not a path"},
           {"reconstruct --no-wait /etc", "not a path"},
           {"reconstruct --no-wait 20261216T000000Z-linked", "is outside " + sessions_.string()},
           {"reconstruct --no-wait --calibration ../../rig 20261216T000100Z-head", "not a path"},
           {"calibrate --no-wait ../sessions", "not a path"},
           {"calibrate --no-wait 20261216T000000Z-linked", "is outside " + sessions_.string()},
           {"calibrate --no-wait --name ../../rig 20261216T000200Z-board", "use letters, digits"},
       }) {
    int code = -1;
    json r = Ctl("--timeout-ms " + testing::StretchedMsArg(3000) + " " + c.args, &code);
    EXPECT_NE(code, 0) << c.args << ": " << last_out_;
    EXPECT_NE(last_out_.find(c.expected), std::string::npos) << c.args << ": " << last_out_;
  }
  EXPECT_EQ(std::distance(fs::recursive_directory_iterator(tmp_.path()), fs::recursive_directory_iterator()), before) << "a file was written";
  EXPECT_TRUE(server_->Running());
}

}  // namespace
}  // namespace hair
