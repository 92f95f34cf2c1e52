// ZeroMQ CURVE security: key pairs, key files, and the ZAP handler that admits only the public
// keys listed in the server's authorized_keys folders (one folder per endpoint).
#pragma once

#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <zmq.hpp>

#include "common/core/status.h"

namespace hair::net {

struct CurveKeyPair {
  std::string public_z85;  // 40 characters
  std::string secret_z85;  // 40 characters; empty when only the public key is known
};

Result<CurveKeyPair> GenerateCurveKeyPair();
// Writes NAME.pub (the public key, one line) and NAME.key (JSON with both keys, mode 0600).
Status WriteCurveKeyPair(const std::filesystem::path& dir, const std::string& name, const CurveKeyPair& keys);
// Reads a NAME.key file (both keys) or a NAME.pub file (public key only).
Result<CurveKeyPair> ReadCurveKeyFile(const std::filesystem::path& path);
// Every *.pub in a folder.
Result<std::set<std::string>> ReadAuthorizedKeys(const std::filesystem::path& dir);

// The server side of a socket: CURVE with this key pair, checked by ZAP under `domain`.
void MakeCurveServer(zmq::socket_t& socket, const CurveKeyPair& server, const std::string& domain);
void MakeCurveClient(zmq::socket_t& socket, const CurveKeyPair& client, const std::string& server_public_z85);

// Answers ZAP requests (RFC 27) on inproc://zeromq.zap.01 of one context: a client is admitted
// when its public key is listed for the domain of the socket it connects to.
class ZapHandler {
 public:
  ZapHandler(zmq::context_t& ctx, std::map<std::string, std::set<std::string>> allowed_by_domain);
  zmq::socket_t& socket() { return socket_; }
  // Handles one pending request; returns a log line saying who was refused, or "" when admitted.
  std::string HandleOne();

 private:
  zmq::socket_t socket_;
  std::map<std::string, std::set<std::string>> allowed_;
};

}  // namespace hair::net
