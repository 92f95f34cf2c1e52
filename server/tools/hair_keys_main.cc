// hair-keys: CURVE key pairs for the server, the stations and the operators.
#include <CLI/CLI.hpp>
#include <iostream>

#include <openssl/rand.h>

#include <cstdio>

#include "common/io/file_util.h"
#include "common/net/curve.h"

namespace fs = std::filesystem;

namespace {

// OUT/console.token: the web console's operator token (hair-server --http), 32 random bytes in
// hex, mode 600; an existing one is replaced.
hair::Status WriteConsoleToken(const fs::path& dir) {
  unsigned char bytes[32];
  if (RAND_bytes(bytes, sizeof bytes) != 1) return hair::Internal("OpenSSL could not draw random bytes for the console token");
  std::string hex;
  char two[3];
  for (unsigned char b : bytes) {
    std::snprintf(two, sizeof two, "%02x", b);
    hex += two;
  }
  std::error_code ec;
  fs::create_directories(dir, ec);
  const fs::path file = dir / "console.token";
  HAIR_RETURN_IF_ERROR(hair::WriteFileAtomic(file, hex + "\n"));
  fs::permissions(file, fs::perms::owner_read | fs::perms::owner_write, ec);
  if (ec) return hair::IoError("cannot make " + file.string() + " private: " + ec.message());
  return hair::Status::Ok();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hair-keys: make the CURVE keys of a hair-rig"};
  app.require_subcommand(1);
  std::string out, name;
  int stations = 4, operators = 1;
  auto* gen = app.add_subcommand("generate", "one key pair: OUT/NAME.key (secret, mode 600) and OUT/NAME.pub");
  gen->add_option("--out", out, "folder")->required();
  gen->add_option("--name", name, "key name, e.g. station-5")->required();
  auto* rig = app.add_subcommand("rig", "a whole rig: server, stations, operators, and the server's authorized_keys");
  rig->add_option("--out", out, "folder")->required();
  rig->add_option("--stations", stations, "station keys to make")->check(CLI::Range(1, 64));
  rig->add_option("--operators", operators, "operator keys to make")->check(CLI::Range(1, 64));
  auto* token = app.add_subcommand("console-token", "a new web console token: OUT/console.token (mode 600), replacing the old one");
  token->add_option("--out", out, "the server's keys folder")->required();
  CLI11_PARSE(app, argc, argv);
  auto make = [](const fs::path& dir, const std::string& n) -> hair::Result<hair::net::CurveKeyPair> {
    HAIR_ASSIGN_OR_RETURN(hair::net::CurveKeyPair k, hair::net::GenerateCurveKeyPair());
    HAIR_RETURN_IF_ERROR(hair::net::WriteCurveKeyPair(dir, n, k));
    return k;
  };
  auto fail = [](const hair::Status& s) {
    std::cerr << "hair-keys: " << s.ToString() << "\n";
    return 1;
  };
  if (*token) {
    if (hair::Status s = WriteConsoleToken(out); !s.ok()) return fail(s);
    std::cout << (fs::path(out) / "console.token").string() << "\n";
    return 0;
  }
  if (*gen) {
    auto k = make(out, name);
    if (!k.ok()) return fail(k.status());
    std::cout << (fs::path(out) / (name + ".pub")).string() << "\n";
    return 0;
  }
  fs::path root(out);
  if (auto k = make(root, "server"); !k.ok()) return fail(k.status());
  for (int i = 1; i <= stations; ++i) {
    std::string n = "station-" + std::to_string(i);
    auto k = make(root / "stations", n);
    if (!k.ok()) return fail(k.status());
    fs::create_directories(root / "authorized_keys" / "stations");
    fs::copy_file(root / "stations" / (n + ".pub"), root / "authorized_keys" / "stations" / (n + ".pub"), fs::copy_options::overwrite_existing);
  }
  for (int i = 1; i <= operators; ++i) {
    std::string n = "operator-" + std::to_string(i);
    auto k = make(root / "operators", n);
    if (!k.ok()) return fail(k.status());
    fs::create_directories(root / "authorized_keys" / "operators");
    fs::copy_file(root / "operators" / (n + ".pub"), root / "authorized_keys" / "operators" / (n + ".pub"), fs::copy_options::overwrite_existing);
  }
  if (hair::Status s = WriteConsoleToken(root); !s.ok()) return fail(s);
  std::cout << "server: " << (root / "server.key").string() << " (copy server.pub to every station and operator)\n"
            << "stations: " << (root / "stations").string() << ", operators: " << (root / "operators").string() << "\n"
            << "web console token: " << (root / "console.token").string() << "\n";
  return 0;
}
