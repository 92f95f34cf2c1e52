// Scale-out on an existing scheduler (issue 14 item 6): deploy/parallel/reconstruct-all.sh with
// GNU parallel, and deploy/slurm/reconstruct-array.sbatch on a real single-node Slurm started
// here from Debian's packages (munged with a generated key, slurmctld and slurmd with a generated
// slurm.conf, all in a temporary folder), each over three small simulated hair sessions with the
// real hair-reconstruct. Where Slurm or parallel cannot run here the test is skipped with the reason.
#include <gtest/gtest.h>
#include <pwd.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "common/io/file_util.h"
#include "tests/integration/child_process.h"
#include "tests/integration/run_tool.h"
#include "tests/support/free_port.h"
#include "tests/support/test_time.h"

namespace hair {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

struct Shell {
  int exit_code = -1;
  std::string out;
};

// A shell command's exit code and output (stdout and stderr).
Shell Sh(const std::string& cmd) {
  Shell r;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string LastLine(const fs::path& file) {
  std::ifstream in(file);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  return last;
}

// The options every run of these tests gives hair-reconstruct: no Blender, the thesis segmentation.
constexpr const char* kReconstructArgs = "--no-render --segmentation thesis";

class ScaleOut : public ::testing::Test {
 public:
  // One simulated hair session, in three copies with their own names.
  static void SetUpTestSuite() {
    dir_ = new testing::ScopedTempDir("hair-scaleout");
    auto sim = testing::RunTool("server/tools/hair-sim", "--out " + (dir_->path() / "sim").string() + " --strands 2000 --no-contact-sheet --json");
    ASSERT_EQ(sim.exit_code, 0) << sim.out;
    const fs::path session = json::parse(sim.out)["sessions"][0]["session"].get<std::string>();
    fs::create_directories(sessions());
    for (const char* s : {"-a", "-b", "-c"}) fs::copy(session, sessions() / (session.filename().string() + s), fs::copy_options::recursive);
    // Not a hair session: left out of the tasks.
    fs::create_directories(sessions() / "notes");
  }
  static void TearDownTestSuite() { delete dir_; }
  static fs::path sessions() { return dir_->path() / "sessions"; }
  static fs::path rig() { return dir_->path() / "sim" / "truth" / "rig.yaml"; }
  static std::string Source(const std::string& relative) { return std::string(HAIR_SOURCE_DIR) + "/" + relative; }
  static std::string Exe() { return testing::BuiltTool("server/tools/hair-reconstruct").string(); }

  // Every session reconstructed into out: its folder with summary.json and strands, its JSON
  // progress ending done, its log.
  static void ExpectEveryOutput(const fs::path& out) {
    int sessions_seen = 0;
    for (const auto& e : fs::directory_iterator(sessions())) {
      const std::string name = e.path().filename().string();
      if (name == "notes") {
        EXPECT_FALSE(fs::exists(out / name)) << "a folder without a manifest is not a task";
        continue;
      }
      ++sessions_seen;
      for (const char* f : {"summary.json", "fused.ply", "strands.hair"}) EXPECT_TRUE(fs::exists(out / name / f)) << name << "/" << f;
      const json done = json::parse(LastLine(out / (name + ".jsonl")), nullptr, false);
      EXPECT_EQ(done.value("event", ""), "done") << name << ": " << done.dump();
      EXPECT_EQ(done.value("out", ""), (out / name).string());
      EXPECT_TRUE(fs::exists(out / (name + ".log"))) << name;
    }
    EXPECT_EQ(sessions_seen, 3);
  }

  static inline testing::ScopedTempDir* dir_ = nullptr;
};

TEST_F(ScaleOut, GnuParallelReconstructsEverySessionOfAFolder) {
  if (Sh("command -v parallel").exit_code != 0) GTEST_SKIP() << "GNU parallel is not installed (apt-get install parallel)";
  const fs::path out = dir_->path() / "parallel-out";
  const auto start = std::chrono::steady_clock::now();
  Shell r = Sh("HAIR_RECONSTRUCT=" + Exe() + " " + Source("deploy/parallel/reconstruct-all.sh") + " " + sessions().string() + " " + rig().string() +
               " " + out.string() + " -j 2 -- " + kReconstructArgs);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_EQ(r.exit_code, 0) << r.out;
  ExpectEveryOutput(out);
  // parallel's job log: a header and one row per session, each with exit value 0.
  std::ifstream log(out / "parallel.joblog");
  std::string line;
  std::getline(log, line);
  int rows = 0;
  while (std::getline(log, line)) {
    std::istringstream cols(line);
    std::string seq, host, start_time, runtime, send, receive, exitval;
    cols >> seq >> host >> start_time >> runtime >> send >> receive >> exitval;
    EXPECT_EQ(exitval, "0") << line;
    ++rows;
  }
  EXPECT_EQ(rows, 3);
  std::printf("GNU parallel -j 2: 3 sessions in %.1f s wall\n%s", wall_s, r.out.c_str());
  // A missing rig is a clear error before anything runs.
  Shell bad = Sh(Source("deploy/parallel/reconstruct-all.sh") + " " + sessions().string() + " /nonexistent.yaml " + out.string());
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.out.find("rig file /nonexistent.yaml does not exist"), std::string::npos) << bad.out;
}

// A single-node Slurm in a folder: munged, slurmctld and slurmd as children, stopped at the end.
class SlurmCluster {
 public:
  explicit SlurmCluster(const fs::path& dir) : dir_(dir) {}
  // Empty when the cluster answers with its node idle; else why it could not start.
  std::string Start() {
    for (const char* exe : {"/usr/sbin/munged", "/usr/sbin/slurmctld", "/usr/sbin/slurmd", "/usr/bin/sbatch", "/usr/bin/sinfo"})
      if (access(exe, X_OK) != 0) return std::string(exe) + " is missing (apt-get install slurmctld slurmd slurm-client munge)";
    fs::create_directories(dir_ / "munge");
    fs::create_directories(dir_ / "state");
    fs::create_directories(dir_ / "spool");
    fs::permissions(dir_ / "munge", fs::perms::owner_all);
    // A fresh key of 1024 random bytes, readable by its owner only.
    std::ifstream random("/dev/urandom", std::ios::binary);
    std::string key(1024, '\0');
    random.read(key.data(), std::streamsize(key.size()));
    if (!WriteFileAtomic(dir_ / "munge" / "munge.key", key).ok()) return "cannot write the munge key";
    fs::permissions(dir_ / "munge" / "munge.key", fs::perms::owner_read | fs::perms::owner_write);
    const std::string m = (dir_ / "munge").string();
    munged_ = std::make_unique<testing::ChildProcess>(
        "/usr/sbin/munged",
        std::vector<std::string>{"-F", "--force", "--socket=" + m + "/munge.sock", "--key-file=" + m + "/munge.key",
                                 "--log-file=" + m + "/munged.log", "--pid-file=" + m + "/munged.pid", "--seed-file=" + m + "/munged.seed"},
        m + "/munged.out");
    for (int i = 0; i < 100 && !fs::exists(m + "/munge.sock"); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (!fs::exists(m + "/munge.sock")) return "munged did not start: " + LastLine(m + "/munged.out");

    const int port = hair::testing::FreeTcpPorts(2);
    const passwd* me = getpwuid(getuid());
    long mem_mb = sysconf(_SC_PHYS_PAGES) / 1024 * sysconf(_SC_PAGE_SIZE) / 1024;
    std::ostringstream conf;
    const std::string d = dir_.string();
    conf << "ClusterName=hairtest\nSlurmctldHost=localhost\nSlurmctldPort=" << port << "\nSlurmdPort=" << port + 1 << "\nSlurmUser=" << me->pw_name
         << "\nSlurmdUser=" << me->pw_name << "\nAuthType=auth/munge\nCredType=cred/munge\nAuthInfo=socket=" << m << "/munge.sock\n"
         << "ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\nSelectType=select/cons_tres\nSelectTypeParameters=CR_Core\nMpiDefault=none\n"
         << "JobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\nJobCompType=jobcomp/none\n"
         << "StateSaveLocation=" << d << "/state\nSlurmdSpoolDir=" << d << "/spool\nSlurmctldPidFile=" << d << "/slurmctld.pid\nSlurmdPidFile=" << d
         << "/slurmd.pid\nSlurmctldLogFile=" << d << "/slurmctld.log\nSlurmdLogFile=" << d << "/slurmd.log\nReturnToService=2\nMinJobAge=300\n"
         << "NodeName=localhost NodeHostname=localhost NodeAddr=127.0.0.1 CPUs=2 RealMemory=" << std::max(1000L, mem_mb / 2) << " State=UNKNOWN\n"
         << "PartitionName=debug Nodes=localhost Default=YES MaxTime=30 State=UP\n";
    if (!WriteFileAtomic(dir_ / "slurm.conf", conf.str()).ok()) return "cannot write slurm.conf";
    ctld_ = std::make_unique<testing::ChildProcess>("/usr/sbin/slurmctld", std::vector<std::string>{"-D", "-f", conf_path()}, d + "/slurmctld.out");
    slurmd_ = std::make_unique<testing::ChildProcess>("/usr/sbin/slurmd", std::vector<std::string>{"-D", "-f", conf_path(), "-N", "localhost"},
                                                      d + "/slurmd.out");
    std::string state;
    for (int i = 0; i < testing::StretchedCount(100); ++i) {
      state = Sh(Env() + "sinfo -h -o %T").out;
      if (state.rfind("idle", 0) == 0) return "";
      if (!ctld_->Running() || !slurmd_->Running()) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    return "the Slurm node did not come up idle (sinfo: " + state + "); slurmctld: " + LastLine(d + "/slurmctld.log") +
           "; slurmd: " + LastLine(d + "/slurmd.log") + LastLine(d + "/slurmd.out");
  }
  ~SlurmCluster() {
    slurmd_.reset();
    ctld_.reset();
    munged_.reset();
  }
  std::string conf_path() const { return (dir_ / "slurm.conf").string(); }
  // The environment prefix every Slurm client command needs here.
  std::string Env() const { return "SLURM_CONF=" + conf_path() + " "; }
  std::string Log() const { return LastLine(dir_ / "slurmctld.log") + "\n" + LastLine(dir_ / "slurmd.log"); }

 private:
  fs::path dir_;
  std::unique_ptr<testing::ChildProcess> munged_, ctld_, slurmd_;
};

TEST_F(ScaleOut, ASlurmJobArrayReconstructsEverySessionOfAFolder) {
  SlurmCluster slurm(dir_->path() / "slurm");
  const auto up = std::chrono::steady_clock::now();
  if (std::string why = slurm.Start(); !why.empty()) GTEST_SKIP() << "Slurm cannot start here: " << why;
  const double up_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - up).count();
  const std::string script = Source("deploy/slurm/reconstruct-array.sbatch");
  Shell list = Sh(script + " --list " + sessions().string());
  ASSERT_EQ(list.exit_code, 0) << list.out;
  EXPECT_NE(list.out.find("sbatch --array=0-2 "), std::string::npos) << list.out;
  const fs::path out = dir_->path() / "slurm-out";
  const auto start = std::chrono::steady_clock::now();
  // Command-line options win over the script's #SBATCH lines: one core and 1 GB per task, so two run at once.
  Shell r =
      Sh("cd " + dir_->path().string() + " && " + slurm.Env() + "HAIR_RECONSTRUCT=" + Exe() +
         " timeout 300 sbatch --wait --array=0-2 --cpus-per-task=1 --mem=1000 --time=10 --output=" + (dir_->path() / "task-%A_%a.out").string() +
         " " + script + " " + sessions().string() + " " + rig().string() + " " + out.string() + " " + kReconstructArgs);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_EQ(r.exit_code, 0) << r.out << "\n" << slurm.Log();
  ExpectEveryOutput(out);
  // One Slurm output per task, each saying hair-reconstruct exited 0.
  int tasks = 0;
  for (const auto& e : fs::directory_iterator(dir_->path()))
    if (e.path().filename().string().rfind("task-", 0) == 0) {
      ++tasks;
      auto text = ReadFileText(e.path());
      ASSERT_TRUE(text.ok());
      EXPECT_NE(text->find("hair-reconstruct exited 0"), std::string::npos) << *text;
      const size_t at = text->find("hair-reconstruct exited");
      if (at != std::string::npos) std::printf("%s: %s\n", e.path().filename().c_str(), text->substr(at, text->find(';', at) - at).c_str());
    }
  EXPECT_EQ(tasks, 3);
  // sbatch --wait polls the job with growing intervals: its wall time is an upper bound.
  std::printf("Slurm up in %.1f s; sbatch --wait returned after %.1f s: %s", up_s, wall_s, r.out.c_str());
}

}  // namespace
}  // namespace hair
