#include "common/net/curve.h"

#include <sys/stat.h>

#include <fstream>
#include <nlohmann/json.hpp>

namespace hair::net {

Result<CurveKeyPair> GenerateCurveKeyPair() {
  char pub[41] = {0}, sec[41] = {0};
  if (zmq_curve_keypair(pub, sec) != 0)
    return Internal(std::string("zmq_curve_keypair failed: ") + zmq_strerror(zmq_errno()) + " (is libzmq built with CURVE?)");
  return CurveKeyPair{pub, sec};
}

Status WriteCurveKeyPair(const std::filesystem::path& dir, const std::string& name, const CurveKeyPair& k) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return IoError("cannot create " + dir.string() + ": " + ec.message());
  std::ofstream(dir / (name + ".pub")) << k.public_z85 << "\n";
  std::filesystem::path key = dir / (name + ".key");
  {
    std::ofstream out(key);
    out << nlohmann::json{{"public", k.public_z85}, {"secret", k.secret_z85}}.dump(2) << "\n";
    if (!out) return IoError("cannot write " + key.string());
  }
  if (chmod(key.c_str(), 0600) != 0) return IoError("cannot make " + key.string() + " private (chmod 600)");
  return Status::Ok();
}

namespace {
bool IsZ85Key(const std::string& s) { return s.size() == 40; }
}  // namespace

Result<CurveKeyPair> ReadCurveKeyFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return NotFound("cannot open key file " + path.string());
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CurveKeyPair k;
  if (path.extension() == ".key") {
    try {
      auto j = nlohmann::json::parse(text);
      k.public_z85 = j.at("public").get<std::string>();
      k.secret_z85 = j.at("secret").get<std::string>();
    } catch (const nlohmann::json::exception& e) {
      return DataLoss(path.string() + ": not a hair-rig key file (" + e.what() + ")");
    }
    if (!IsZ85Key(k.secret_z85)) return DataLoss(path.string() + ": the secret key must be 40 Z85 characters");
  } else {
    k.public_z85 = text.substr(0, text.find_first_of("\r\n"));
  }
  if (!IsZ85Key(k.public_z85)) return DataLoss(path.string() + ": the public key must be 40 Z85 characters");
  return k;
}

Result<std::set<std::string>> ReadAuthorizedKeys(const std::filesystem::path& dir) {
  std::set<std::string> keys;
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return NotFound("authorized keys folder " + dir.string() + " does not exist");
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() != ".pub") continue;
    HAIR_ASSIGN_OR_RETURN(CurveKeyPair k, ReadCurveKeyFile(e.path()));
    keys.insert(k.public_z85);
  }
  return keys;
}

void MakeCurveServer(zmq::socket_t& s, const CurveKeyPair& server, const std::string& domain) {
  s.set(zmq::sockopt::zap_domain, domain);
  s.set(zmq::sockopt::curve_server, true);
  s.set(zmq::sockopt::curve_secretkey, server.secret_z85);
}

void MakeCurveClient(zmq::socket_t& s, const CurveKeyPair& client, const std::string& server_public) {
  s.set(zmq::sockopt::curve_serverkey, server_public);
  s.set(zmq::sockopt::curve_publickey, client.public_z85);
  s.set(zmq::sockopt::curve_secretkey, client.secret_z85);
}

ZapHandler::ZapHandler(zmq::context_t& ctx, std::map<std::string, std::set<std::string>> allowed)
    : socket_(ctx, zmq::socket_type::rep), allowed_(std::move(allowed)) {
  socket_.set(zmq::sockopt::linger, 0);
  socket_.bind("inproc://zeromq.zap.01");
}

std::string ZapHandler::HandleOne() {
  std::vector<zmq::message_t> f;
  do {
    zmq::message_t m;
    if (!socket_.recv(m, zmq::recv_flags::dontwait)) return "";
    f.push_back(std::move(m));
  } while (socket_.get(zmq::sockopt::rcvmore));
  // version, request id, domain, address, identity, mechanism, credentials...
  std::string version = f.size() > 0 ? f[0].to_string() : "", request = f.size() > 1 ? f[1].to_string() : "";
  std::string domain = f.size() > 2 ? f[2].to_string() : "", address = f.size() > 3 ? f[3].to_string() : "";
  std::string mechanism = f.size() > 5 ? f[5].to_string() : "";
  std::string key;
  if (mechanism == "CURVE" && f.size() > 6 && f[6].size() == 32) {
    char z85[41] = {0};
    zmq_z85_encode(z85, static_cast<const uint8_t*>(f[6].data()), 32);
    key = z85;
  }
  auto it = allowed_.find(domain);
  bool ok = version == "1.0" && !key.empty() && it != allowed_.end() && it->second.count(key);
  std::vector<std::string> reply{"1.0", request, ok ? "200" : "400", ok ? "OK" : "key not authorized for " + domain, ok ? key : "", ""};
  for (size_t i = 0; i < reply.size(); ++i)
    socket_.send(zmq::buffer(reply[i]), i + 1 < reply.size() ? zmq::send_flags::sndmore : zmq::send_flags::none);
  if (ok) return "";
  return "refused " + (key.empty() ? mechanism + " client" : "key " + key) + " from " + address + " on the " + domain + " endpoint";
}

}  // namespace hair::net
