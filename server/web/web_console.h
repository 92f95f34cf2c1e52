// hair-server's operator web console (issue 17): the console's static files and a JSON API over
// HTTP (cpp-httplib), every call checked against the operator token. The API's operator actions
// go through service::OperatorClient, the client hairctl uses, over an in-process transport to the
// server's operator API (CaptureServer::AskLocal): one code path, two front ends. Session images,
// manifests, annotation files and job outputs are read here; annotations are validated with the
// strand pipeline's reader (common/io/strand_annotations.h) and written beside the session store.
#pragma once

#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>

#include "common/core/status.h"
#include "server/service/operator_client.h"
#include "server/service/preview_store.h"

namespace hair::web {

struct WebConsoleOptions {
  // Address the console listens on, HOST:PORT; localhost unless configured (port 0: any free one).
  std::string listen = "127.0.0.1:8470";
  // The operator token every /api/ call must carry (header "Authorization: Bearer T", or ?token=T
  // for links and images); at least 16 characters.
  std::string token;
  // Folder of the console's static files (index.html, *.js, *.css).
  std::filesystem::path static_root;
  // The server's session store, read here for manifests and images (never written).
  std::filesystem::path session_root = "sessions";
  // Annotation files, <annotation_root>/<session>.json: beside the store, never inside a session.
  std::filesystem::path annotation_root = "annotations";
  // The reconstruction store: finished jobs' files (report.html, renders) are served from it.
  std::filesystem::path reconstruction_root = "reconstructions";
  // Largest request body taken, bytes (>= 64 KiB); a larger one is refused with 413 before it is
  // read. An annotation file of four views with a thousand strands each is about 2 MB.
  size_t max_body_bytes = 32u << 20;
  Status Validate() const;
};

class WebConsole {
 public:
  // client: the operator client the API's actions go through; previews: the stations' live
  // previews (may be null: none shown).
  WebConsole(WebConsoleOptions options, service::OperatorClient client, const service::PreviewStore* previews);
  ~WebConsole();
  WebConsole(const WebConsole&) = delete;
  WebConsole& operator=(const WebConsole&) = delete;

  // Binds the address and serves on the console's own threads until Stop.
  Status Start();
  // The port bound (after Start).
  int port() const;
  void Stop();

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

// The console's files: share/hair-rig/web beside the installed executable, else the source tree's
// server/web/console (a build tree).
std::filesystem::path DefaultConsoleRoot();

// Reads the token from a file (its first line, surrounding whitespace dropped).
Result<std::string> ReadConsoleToken(const std::filesystem::path& path);

}  // namespace hair::web
