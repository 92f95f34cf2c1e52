#include "server/service/reconstruct_job.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <thread>

extern char** environ;

namespace hair::service {
namespace {

using Clock = std::chrono::steady_clock;

// The last line of the child's log that says something, for a child that died without an error line.
std::string LastLogLine(const std::filesystem::path& log) {
  std::ifstream in(log);
  std::string line, last;
  while (std::getline(in, line))
    if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
  return last;
}

std::string ExitText(int status) {
  if (WIFEXITED(status)) return "exited with status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return std::string("was killed by signal ") + std::to_string(WTERMSIG(status)) + " (" + strsignal(WTERMSIG(status)) + ")";
  return "ended with wait status " + std::to_string(status);
}

}  // namespace

ReconstructProgress ApplyReconstructEvent(ReconstructProgress p, const ReconstructEvent& e) {
  using K = ReconstructEventKind;
  if (!e.stage.empty()) p.stage = e.stage;
  switch (e.kind) {
    case K::kStage:
      if (e.count > 0 && e.index >= 1) {
        const bool ended = e.state == "done" || e.state == "reused";
        p.fraction = std::max(p.fraction, std::min(1.0, double(ended ? e.index : e.index - 1) / e.count));
        p.message = "stage " + std::to_string(e.index) + " of " + std::to_string(e.count) + (e.state.empty() ? "" : ", " + e.state);
      } else {
        p.message = e.state;
      }
      break;
    case K::kProgress:
      p.fraction = std::max(p.fraction, std::clamp(e.overall, 0.0, 1.0));
      p.message = e.step;
      break;
    case K::kDone:
      p.fraction = 1;
      p.stage = "done";
      p.message.clear();
      break;
    case K::kError: p.message = e.message; break;
    case K::kCancelled: p.message = "cancelled"; break;
  }
  return p;
}

Status ReconstructProcessOptions::Validate() const {
  if (executable.empty()) return InvalidArgument("no hair-reconstruct executable given");
  if (access(executable.c_str(), X_OK) != 0) return NotFound(executable.string() + " is not an executable file (give hair-server --reconstruct-exe)");
  if (log_path.empty()) return InvalidArgument("no log path given");
  if (!(cancel_grace_s >= 0.1 && cancel_grace_s <= 600)) return InvalidArgument("cancel_grace_s must be 0.1..600");
  return Status::Ok();
}

Result<ReconstructOutcome> RunReconstructProcess(const ReconstructProcessOptions& o, const std::atomic<bool>& cancel,
                                                 const std::function<void(const ReconstructEvent&)>& on_event,
                                                 const std::function<void(const std::string&, const Status&)>& on_bad_line) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0) return IoError(std::string("cannot make a pipe: ") + std::strerror(errno));
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&fa, fds[1], 1);
  posix_spawn_file_actions_addopen(&fa, 2, o.log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  posix_spawnattr_setpgroup(&attr, 0);  // its own group, so that SIGKILL reaches what it started too
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP);
  std::vector<std::string> args{o.executable.string()};
  args.insert(args.end(), o.args.begin(), o.args.end());
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const auto start = Clock::now();
  pid_t pid = -1;
  const int err = posix_spawn(&pid, o.executable.c_str(), &fa, &attr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  close(fds[1]);
  if (err != 0) {
    close(fds[0]);
    return IoError("cannot start " + o.executable.string() + ": " + std::strerror(err));
  }

  ReconstructOutcome out;
  const ReconstructEvent* last_end = nullptr;
  ReconstructEvent end_event;
  std::string buffer, last_stage;
  bool eof = false, term_sent = false, kill_sent = false;
  Clock::time_point kill_at;
  int status = 0;
  auto handle_line = [&](const std::string& line) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) return;
    auto e = pipeline::ParseReconstructEventLine(line);
    if (!e.ok()) {
      if (on_bad_line) on_bad_line(line, e.status());
      return;
    }
    if (!e->stage.empty()) last_stage = e->stage;
    using K = ReconstructEventKind;
    if (e->kind == K::kDone || e->kind == K::kError || e->kind == K::kCancelled) end_event = *e, last_end = &end_event;
    if (on_event) on_event(*e);
  };
  // One read from the pipe, its whole lines handled; false at its end (or nothing there, non-blocking).
  auto read_some = [&] {
    char chunk[4096];
    const ssize_t n = read(fds[0], chunk, sizeof chunk);
    if (n <= 0) return n < 0 && errno == EINTR;
    buffer.append(chunk, size_t(n));
    for (size_t nl; (nl = buffer.find('\n')) != std::string::npos; buffer.erase(0, nl + 1)) handle_line(buffer.substr(0, nl));
    if (buffer.size() > (1u << 20)) {  // a line longer than any the tool prints is not its JSON
      if (on_bad_line) on_bad_line(buffer.substr(0, 200), InvalidArgument("a line of more than 1 MiB"));
      buffer.clear();
    }
    return true;
  };
  for (;;) {
    if (cancel && !term_sent) {
      kill(pid, SIGTERM);
      term_sent = true;
      kill_at = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.cancel_grace_s));
    }
    if (term_sent && !kill_sent && Clock::now() >= kill_at) {
      kill(-pid, SIGKILL);  // the child has not been reaped, so its group id is still its own
      kill_sent = true;
    }
    if (!eof) {
      pollfd pfd{fds[0], POLLIN, 0};
      if (poll(&pfd, 1, 100) > 0) {
        eof = !read_some();
      } else if (waitpid(pid, &status, WNOHANG) == pid) {
        // Exited while something it started still holds the pipe open: take what is there and stop.
        fcntl(fds[0], F_SETFL, O_NONBLOCK);
        while (read_some()) {
        }
        break;
      }
      continue;
    }
    const pid_t w = waitpid(pid, &status, WNOHANG);
    if (w == pid || (w < 0 && errno != EINTR)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  close(fds[0]);
  if (!buffer.empty()) handle_line(buffer);
  out.time_s = std::chrono::duration<double>(Clock::now() - start).count();
  out.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : WIFSIGNALED(status) ? 128 + WTERMSIG(status) : -1;
  out.stage = last_stage;
  using K = ReconstructEventKind;
  if (last_end && last_end->kind == K::kDone && out.exit_code == 0) {
    out.end = ReconstructOutcome::End::kDone;
    out.out = last_end->out;
    out.reused = last_end->reused;
  } else if (last_end && last_end->kind == K::kError) {
    out.end = ReconstructOutcome::End::kFailed;
    if (!last_end->stage.empty()) out.stage = last_end->stage;
    out.message = last_end->message;
  } else if (term_sent) {
    out.end = ReconstructOutcome::End::kCancelled;
    out.message = std::string(kill_sent ? "did not stop within the grace after SIGTERM and was killed" : "stopped on SIGTERM") + " (" +
                  o.executable.filename().string() + " " + ExitText(status) + ")";
  } else {
    out.end = ReconstructOutcome::End::kFailed;
    const std::string last = LastLogLine(o.log_path);
    out.message = o.executable.filename().string() + " " + ExitText(status) +
                  (last_end && last_end->kind == K::kDone ? " after printing done" : " without an error line") +
                  (last.empty() ? "; its log " + o.log_path.string() + " is empty" : "; the last line of " + o.log_path.string() + ": " + last);
  }
  return out;
}

std::filesystem::path DefaultReconstructExecutable() {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path beside = self.parent_path() / "hair-reconstruct";
    if (access(beside.c_str(), X_OK) == 0) return beside;
  }
  if (const char* path = std::getenv("PATH")) {
    std::string p = path;
    for (size_t start = 0; start <= p.size();) {
      size_t end = p.find(':', start);
      if (end == std::string::npos) end = p.size();
      const fs::path candidate = fs::path(p.substr(start, end - start)) / "hair-reconstruct";
      if (end > start && access(candidate.c_str(), X_OK) == 0) return candidate;
      start = end + 1;
    }
  }
  return {};
}

}  // namespace hair::service
