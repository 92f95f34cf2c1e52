// The web console's HTTP layer against a real CaptureServer on loopback, through cpp-httplib's
// client: the token is checked on every API call, the operator actions reach the server's
// operator API, and annotations are validated by the pipeline's reader and saved beside the store.
#include "server/web/web_console.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <thread>

#include "common/io/file_util.h"
#include "common/io/session_store.h"
#include "common/io/strand_annotations.h"
#include "tests/unit/service/live_server.h"

// After Eigen (through live_server.h): httplib.h brings <resolv.h>, whose _res macro breaks
// Eigen's headers when they come later.
#include <httplib.h>

namespace hair::web {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kToken = "0123456789abcdef0123456789abcdef";

TEST(WebConsoleOptions, DefaultsAreValidOnceATokenIsGiven) {
  WebConsoleOptions o;
  o.static_root = DefaultConsoleRoot();
  EXPECT_NE(o.Validate().message().find("token is missing"), std::string::npos) << o.Validate().message();
  o.token = kToken;
  EXPECT_TRUE(o.Validate().ok()) << o.Validate().message();
  o.listen = "8470";
  EXPECT_NE(o.Validate().message().find("expected HOST:PORT"), std::string::npos);
  o.listen = "127.0.0.1:8470";
  o.static_root = "/nonexistent";
  EXPECT_EQ(o.Validate().code(), StatusCode::kNotFound);
}

class WebConsoleTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(live_.bound().ok());
    WebConsoleOptions o;
    o.listen = "127.0.0.1:0";
    o.token = kToken;
    o.static_root = DefaultConsoleRoot();
    o.session_root = live_.session_root();
    o.annotation_root = tmp_.path() / "annotations";
    o.reconstruction_root = tmp_.path() / "reconstructions";
    service::OperatorClient in_process({}, [this](net::Payload p, int timeout_ms) { return live_.server().AskLocal(std::move(p), timeout_ms); });
    console_ = std::make_unique<WebConsole>(o, in_process, &live_.server().previews());
    ASSERT_TRUE(console_->Start().ok());
    client_ = std::make_unique<httplib::Client>("127.0.0.1", console_->port());
    client_->set_bearer_token_auth(kToken);
  }
  // A session of the store with one station's DSLR photo.
  std::string MakeSession() {
    auto w = SessionWriter::Begin(live_.session_root(), "20261216T120000Z-head");
    EXPECT_TRUE(w.ok());
    EXPECT_TRUE(w->AddFile("station-1/dslr.jpg", std::string("not really a jpeg")).ok());
    SessionManifest m;
    m.label = "head";
    ManifestStation s1;
    s1.station_id = 1;
    s1.present = true;
    m.stations.push_back(s1);
    EXPECT_TRUE(w->Commit(m).ok());
    return "20261216T120000Z-head";
  }
  static std::string Annotation(const std::string& session, int points) {
    json pts = json::array();
    for (int i = 0; i < points; ++i) pts.push_back({100.0 + i, 200.0 + 10 * i});
    return json{{"format", "hair-rig strand annotations"},
                {"version", 1},
                {"session", session},
                {"image_space", "dslr"},
                {"views",
                 {{{"station", 1},
                   {"image", "station-1/dslr.jpg"},
                   {"width", 4752},
                   {"height", 3168},
                   {"crop_box", {50, 60, 700, 800}},
                   {"strands", {{{"id", 0}, {"points", pts}}}}}}}}
        .dump();
  }

  // Reconstruct jobs run tmp_/hair-reconstruct (a test writes it) into tmp_/reconstructions.
  static service::CaptureServerOptions ServerOptions(const fs::path& dir) {
    service::CaptureServerOptions o;
    o.reconstruct_executable = dir / "hair-reconstruct";
    o.reconstruction_root = dir / "reconstructions";
    return o;
  }

  testing::ScopedTempDir tmp_{"hair-web"};
  service::LiveServer live_{ServerOptions(tmp_.path())};
  std::unique_ptr<WebConsole> console_;
  std::unique_ptr<httplib::Client> client_;
};

TEST_F(WebConsoleTest, EveryApiCallNeedsTheToken) {
  httplib::Client bare("127.0.0.1", console_->port());
  auto none = bare.Get("/api/stations");
  ASSERT_TRUE(none);
  EXPECT_EQ(none->status, 401);
  EXPECT_NE(none->body.find("operator token"), std::string::npos);
  bare.set_bearer_token_auth("0123456789abcdef0123456789abcdeX");
  EXPECT_EQ(bare.Get("/api/sessions")->status, 401);
  EXPECT_EQ(bare.Post("/api/capture", "{}", "application/json")->status, 401);
  auto page = bare.Get("/");  // the page itself asks for the token
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_NE(page->body.find("app.js"), std::string::npos);
  auto query = httplib::Client("127.0.0.1", console_->port()).Get(std::string("/api/stations?token=") + kToken);
  EXPECT_EQ(query->status, 200);
}

TEST_F(WebConsoleTest, OperatorActionsGetTheOperatorApisAnswers) {
  auto st = client_->Get("/api/stations");
  ASSERT_TRUE(st);
  EXPECT_EQ(st->status, 200);
  EXPECT_EQ(json::parse(st->body), (json{{"ok", true}, {"stations", json::array()}}));
  auto cap = client_->Post("/api/capture", R"({"label": "head", "frames": 4})", "application/json");
  EXPECT_EQ(cap->status, 409);
  EXPECT_EQ(json::parse(cap->body)["error"], "the server says: no station is connected; start hair-node on the station PCs");
  auto bad = client_->Post("/api/capture", R"({"label": "head", "kind": "wig"})", "application/json");
  EXPECT_EQ(bad->status, 400);
  auto job = client_->Get("/api/jobs/reconstruct-9");
  EXPECT_EQ(job->status, 404);
  EXPECT_EQ(json::parse(job->body)["error"], "the server says: no job 'reconstruct-9' on this server (jobs do not outlive a server restart)");
  auto rec = client_->Post("/api/reconstruct", R"({"session": "nope", "annotations": true})", "application/json");
  EXPECT_NE(json::parse(rec->body)["error"].get<std::string>().find("not in the store"), std::string::npos) << rec->body;
}

TEST_F(WebConsoleTest, AWrongTypedFieldOrAnOversizedBodyIsTheCallersErrorAndSaysWhich) {
  auto frames = client_->Post("/api/capture", R"({"label": "head", "frames": "eight"})", "application/json");
  ASSERT_TRUE(frames);
  EXPECT_EQ(frames->status, 400);
  EXPECT_EQ(json::parse(frames->body)["error"], "field 'frames' is string; expected a number");
  auto half = client_->Post("/api/capture", R"({"frames": 2.5})", "application/json");
  EXPECT_EQ(half->status, 400);
  EXPECT_EQ(json::parse(half->body)["error"], "frames 2.5: expected a whole number 1..64");
  auto label = client_->Post("/api/capture", R"({"label": 7})", "application/json");
  EXPECT_EQ(json::parse(label->body)["error"], "field 'label' is number; expected a string");
  auto sessions = client_->Post("/api/calibrate", R"({"sessions": "s1"})", "application/json");
  EXPECT_EQ(sessions->status, 400);
  EXPECT_EQ(json::parse(sessions->body)["error"], "field 'sessions' is string; expected an array of session names");
  auto flag = client_->Post("/api/reconstruct", R"({"session": "s", "annotations": "yes"})", "application/json");
  EXPECT_EQ(flag->status, 400);
  EXPECT_EQ(json::parse(flag->body)["error"], "field 'annotations' is string; expected true or false");
  auto array = client_->Post("/api/capture", "[1, 2]", "application/json");
  EXPECT_EQ(array->status, 400);

  const std::string huge(WebConsoleOptions{}.max_body_bytes + 1, ' ');
  auto big = client_->Put("/api/annotations/x", huge, "application/json");
  ASSERT_TRUE(big);
  EXPECT_EQ(big->status, 413);
  EXPECT_EQ(json::parse(big->body)["error"], "the request body is larger than " + std::to_string(WebConsoleOptions{}.max_body_bytes) + " bytes");
  auto unknown = client_->Get("/api/nothing-here");
  EXPECT_EQ(unknown->status, 404);
  EXPECT_EQ(json::parse(unknown->body)["ok"], false);
}

TEST_F(WebConsoleTest, AnnotationsAreValidatedAndSavedBesideTheStore) {
  const std::string session = MakeSession();
  auto listed = json::parse(client_->Get("/api/sessions")->body);
  ASSERT_EQ(listed["sessions"].size(), 1u);
  EXPECT_EQ(listed["sessions"][0]["stations"][0]["dslr"], true);
  EXPECT_EQ(listed["sessions"][0]["annotated"], false);
  EXPECT_EQ(client_->Get("/api/annotations/" + session)->status, 404);

  auto saved = client_->Put("/api/annotations/" + session, Annotation(session, 3), "application/json");
  ASSERT_EQ(saved->status, 200) << saved->body;
  const fs::path file = tmp_.path() / "annotations" / (session + ".json");
  EXPECT_EQ(json::parse(saved->body)["path"], fs::absolute(file).string());
  auto back = ReadStrandAnnotations(file);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->views.size(), 1u);
  EXPECT_EQ(back->views[0].strands[0].points_px.size(), 3u);
  EXPECT_EQ(back->views[0].crop_box, (std::array<int, 4>{50, 60, 700, 800}));

  auto refused = client_->Put("/api/annotations/" + session, Annotation(session, 1), "application/json");
  EXPECT_EQ(refused->status, 400);
  EXPECT_NE(json::parse(refused->body)["error"].get<std::string>().find("expected at least 2 (root to tip)"), std::string::npos) << refused->body;
  EXPECT_EQ(ReadStrandAnnotations(file)->views[0].strands[0].points_px.size(), 3u);
  EXPECT_EQ(client_->Put("/api/annotations/" + session, Annotation("other", 3), "application/json")->status, 400);
  EXPECT_EQ(client_->Put("/api/annotations/..", Annotation(session, 3), "application/json")->status, 400);
  EXPECT_EQ(client_->Put("/api/annotations/20261216T120000Z-none", Annotation("20261216T120000Z-none", 3), "application/json")->status, 404);

  auto v = VerifySession(live_.session_root() / session);  // nothing was written into the session
  ASSERT_TRUE(v.ok());
  EXPECT_TRUE(v->ok()) << v->BriefReport();
  EXPECT_EQ(json::parse(client_->Get("/api/sessions")->body)["sessions"][0]["annotated"], true);
}

// Session and annotation names come from URLs and bodies: none of them reaches a file outside the
// session store or the annotation folder, by "..", an absolute path, or a symlink planted there.
TEST_F(WebConsoleTest, NamesAndPathsThatLeaveTheStoresAreRefused) {
  const std::string session = MakeSession();
  const fs::path outside = tmp_.path() / "outside.json";
  ASSERT_TRUE(WriteFileAtomic(outside, std::string("kept\n")).ok());
  auto error_of = [](const httplib::Result& r) { return r ? json::parse(r->body, nullptr, false).value("error", std::string()) : std::string(); };

  // An image path in the annotations that climbs out of the session.
  std::string climbing = Annotation(session, 3);
  const std::string image = "station-1/dslr.jpg";
  climbing.replace(climbing.find(image), image.size(), "station-1/../../../outside.json");
  auto up = client_->Put("/api/annotations/" + session, climbing, "application/json");
  ASSERT_TRUE(up);
  EXPECT_EQ(up->status, 400);
  EXPECT_NE(error_of(up).find("is not in the session"), std::string::npos) << up->body;

  // The annotation file is a symlink to a file outside: neither written through nor read.
  fs::create_directories(tmp_.path() / "annotations");
  fs::create_symlink(outside, tmp_.path() / "annotations" / (session + ".json"));
  auto put = client_->Put("/api/annotations/" + session, Annotation(session, 3), "application/json");
  ASSERT_TRUE(put);
  EXPECT_EQ(put->status, 400);
  EXPECT_NE(error_of(put).find("is outside"), std::string::npos) << put->body;
  EXPECT_EQ(*ReadFileText(outside), "kept\n");
  auto get = client_->Get("/api/annotations/" + session);
  ASSERT_TRUE(get);
  EXPECT_EQ(get->status, 400);
  EXPECT_NE(error_of(get).find("resolves to " + fs::canonical(outside).string()), std::string::npos) << get->body;

  // A session name that is a symlink out of the store.
  auto w = SessionWriter::Begin(tmp_.path() / "elsewhere", "20261216T130000Z-away");
  ASSERT_TRUE(w.ok());
  ASSERT_TRUE(w->Commit(SessionManifest{}).ok());
  fs::create_directory_symlink(tmp_.path() / "elsewhere" / "20261216T130000Z-away", live_.session_root() / "20261216T130000Z-linked");
  auto linked = client_->Get("/api/sessions/20261216T130000Z-linked");
  ASSERT_TRUE(linked);
  EXPECT_EQ(linked->status, 400);
  EXPECT_NE(error_of(linked).find("is outside " + live_.session_root().string()), std::string::npos) << linked->body;
  EXPECT_EQ(client_->Get("/api/sessions/20261216T130000Z-linked/stations/1/dslr")->status, 400);
  EXPECT_NE(client_->Get("/api/sessions/..%2F..%2Fetc")->status, 200);

  // A job's output folder holds its report and a symlink planted to the file outside.
  fs::create_directories(live_.session_root().parent_path() / "calibrations");
  ASSERT_TRUE(WriteFileAtomic(live_.session_root().parent_path() / "calibrations" / "rig-a.yaml", std::string("stations: []\n")).ok());
  const fs::path exe = tmp_.path() / "hair-reconstruct";
  ASSERT_TRUE(WriteFileAtomic(exe, "#!/bin/sh\nmkdir -p \"$5\"\necho '<html></html>' > \"$5/report.html\"\nln -s " + outside.string() +
                                       " \"$5/leak.json\"\necho '{\"event\":\"done\",\"out\":\"'$5'\",\"summary\":\"'$5'/summary.json\",\"reused\":[],\"time_s\":0.1}'\n")
                  .ok());
  fs::permissions(exe, fs::perms::owner_all);
  auto started = client_->Post("/api/reconstruct", json{{"session", session}}.dump(), "application/json");
  ASSERT_TRUE(started);
  ASSERT_EQ(started->status, 200) << started->body;
  const std::string job = json::parse(started->body)["job_id"];
  std::string state;
  for (int i = 0; i < 100 && state != "succeeded" && state != "failed"; ++i) {
    state = json::parse(client_->Get("/api/jobs/" + job)->body).value("state", "");
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(state, "succeeded") << client_->Get("/api/jobs/" + job)->body;
  const std::string files = "/api/jobs/" + job + "/files/";
  EXPECT_EQ(client_->Get(files + "report.html")->status, 200);
  auto leak = client_->Get(files + "leak.json");
  ASSERT_TRUE(leak);
  EXPECT_EQ(leak->status, 400);
  EXPECT_NE(error_of(leak).find("resolves to " + fs::canonical(outside).string()), std::string::npos) << leak->body;
  EXPECT_EQ(client_->Get(files + "..%2F..%2Foutside.json")->status, 400);
  EXPECT_EQ(client_->Get(files + "%2F" + outside.relative_path().string())->status, 400);
}

}  // namespace
}  // namespace hair::web
