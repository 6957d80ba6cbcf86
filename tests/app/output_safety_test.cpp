// The command line's write guarantees (docs/cli.md, "Output directories"): a full
// disk, a late error, SIGINT/SIGTERM or SIGKILL never leave a truncated file under
// its final name, never a directory mixing two runs, and never replace a previous
// run with an incomplete one; stale temporaries of killed runs are removed by the
// next run; identical runs give byte-identical images.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "penumbra/core/version.h"
#include "test_support.h"

extern char** environ;

namespace penumbra {
namespace {

namespace fs = std::filesystem;
using test::runCli;

std::string q(const fs::path& p) {
  std::string s = "'";
  s += p.string();
  s += "'";
  return s;
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

/// Every regular file under `dir`, relative path -> bytes.
std::map<std::string, std::string> snapshot(const fs::path& dir) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) m[fs::relative(e.path(), dir).string()] = slurp(e.path());
  return m;
}

int temporariesIn(const fs::path& dir) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path().filename().string().rfind(".tmp-", 0) == 0;
  return n;
}

int lineCount(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

/// The CLI started in the background (stdout and stderr to files in `dir`).
struct Background {
  pid_t pid = -1;
  fs::path errFile;
  Background(const std::vector<std::string>& args, const fs::path& dir) {
    errFile = dir / "stderr.txt";
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, (dir / "stdout.txt").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&fa, 2, errFile.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    std::vector<std::string> all = {PENUMBRA_CLI_PATH};
    all.insert(all.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    EXPECT_EQ(posix_spawn(&pid, PENUMBRA_CLI_PATH, &fa, nullptr, argv.data(), environ), 0);
    posix_spawn_file_actions_destroy(&fa);
  }
  /// Exit code, or 1000 + signal when killed by a signal.
  int wait() {
    int status = 0;
    ::waitpid(pid, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : 1000 + WTERMSIG(status);
  }
};

/// Waits until a staging directory of `pid` appears in `parent` (the run passed
/// validation and started rendering).
bool waitForStaging(const fs::path& parent, pid_t pid) {
  const std::string prefix = ".tmp-" + std::to_string(pid) + "-";
  for (int i = 0; i < 1200; ++i) {
    for (const auto& e : fs::directory_iterator(parent))
      if (e.path().filename().string().rfind(prefix, 0) == 0) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

/// A first, complete run into root/out to be protected.
std::map<std::string, std::string> previousRun(const fs::path& root) {
  const auto r = runCli("render analytic -q --resolution 96x64 --out " + q(root / "out"));
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(fs::exists(root / "out" / ".penumbra-output"));
  return snapshot(root / "out");
}

// A long render: 4096 shadow rays per pixel (about 20 s in Release).
const std::vector<std::string> kLongRender = {"render", "two_objects", "-q", "--algo", "reference",
                                              "--param", "samples=4096"};

TEST(OutputSafety, AFullDiskFailsWithOneLineAndKeepsThePreviousRun) {
  const fs::path root = test::freshTempDir("full");
  const auto before = previousRun(root);
  // ulimit -f: writes beyond 64 KiB fail with EFBIG, as on a full disk; position.exr
  // needs more than that.
  const std::string cmd = "bash -c \"ulimit -f 64; '" PENUMBRA_CLI_PATH "' render analytic -q --algo pcf --out " +
                          q(root / "out") + "\" 2>" + q(root / "err.txt");
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 2);
  const std::string err = slurp(root / "err.txt");
  EXPECT_EQ(lineCount(err), 1) << err;
  EXPECT_NE(err.find("cannot write: File too large"), std::string::npos) << err;
  EXPECT_NE(err.find((root / "out").string() + "/"), std::string::npos) << "names the final path: " << err;
  EXPECT_EQ(snapshot(root / "out"), before);
  EXPECT_EQ(temporariesIn(root), 0);

  // compare: no metrics.csv of 0 bytes, no truncated sheet.png; no directory at all.
  const std::string cmp = "bash -c \"ulimit -f 64; '" PENUMBRA_CLI_PATH
                          "' compare analytic -q --algos hard --reference-samples 16 --out " +
                          q(root / "cmp") + "\" 2>" + q(root / "err2.txt");
  const int s2 = std::system(cmp.c_str());
  ASSERT_TRUE(WIFEXITED(s2));
  EXPECT_EQ(WEXITSTATUS(s2), 2) << slurp(root / "err2.txt");
  EXPECT_FALSE(fs::exists(root / "cmp"));
  EXPECT_EQ(temporariesIn(root), 0);
}

TEST(OutputSafety, AnErrorFoundDuringTheRunKeepsThePreviousRun) {
  const fs::path root = test::freshTempDir("late");
  const auto before = previousRun(root);
  // analytic rejects two_objects when it starts the frame, after the staging began.
  const auto r = runCli("render two_objects -q --algo analytic --out " + q(root / "out"));
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_EQ(lineCount(r.err), 1) << r.err;
  EXPECT_EQ(snapshot(root / "out"), before);
  EXPECT_EQ(temporariesIn(root), 0);
}

TEST(OutputSafety, SigtermAndSigintStopCleanlyWithTheirExitCodes) {
  const fs::path root = test::freshTempDir("signals");
  const auto before = previousRun(root);
  for (const int sig : {SIGTERM, SIGINT}) {
    std::vector<std::string> args = kLongRender;
    args.push_back("--out");
    args.push_back((root / "out").string());
    Background run(args, root);
    ASSERT_TRUE(waitForStaging(root, run.pid));
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    ::kill(run.pid, sig);
    EXPECT_EQ(run.wait(), 128 + sig) << slurp(run.errFile);
    EXPECT_NE(slurp(run.errFile).find(sig == SIGTERM ? "interrupted by SIGTERM" : "interrupted by SIGINT"),
              std::string::npos);
    EXPECT_EQ(snapshot(root / "out"), before);
    EXPECT_EQ(temporariesIn(root), 0) << "the staging directory was removed";
  }
}

TEST(OutputSafety, AKilledRunLeavesOnlyStagingWhichTheNextRunRemoves) {
  const fs::path root = test::freshTempDir("sigkill");
  const auto before = previousRun(root);
  std::vector<std::string> args = kLongRender;
  args.push_back("--out");
  args.push_back((root / "out").string());
  Background run(args, root);
  ASSERT_TRUE(waitForStaging(root, run.pid));
  ::kill(run.pid, SIGKILL);
  EXPECT_EQ(run.wait(), 1000 + SIGKILL);
  EXPECT_EQ(snapshot(root / "out"), before);  // never a mix of the two runs
  EXPECT_EQ(temporariesIn(root), 1);          // the killed run's staging directory
  const auto r = runCli("render analytic -q --algo pcf --resolution 96x64 --out " + q(root / "out"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(temporariesIn(root), 0);
}

TEST(OutputSafety, DirectoriesThatAreNotPenumbraOutputAreRefused) {
  const fs::path root = test::freshTempDir("userdir");
  fs::create_directories(root / "docs");
  test::writeFile(root / "docs" / "notes.txt", "mine");
  const auto r = runCli("render analytic -q --out " + q(root / "docs"));
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_EQ(lineCount(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("not a Penumbra output directory"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(root / "docs" / "notes.txt"), "mine");
}

TEST(OutputSafety, IdenticalRunsGiveByteIdenticalImages) {
  const fs::path root = test::freshTempDir("repro");
  for (const char* d : {"a", "b"}) {
    const auto r = runCli("render analytic -q --algo esm --resolution 96x64 --out " + q(root / d));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    if (d[0] == 'a') std::this_thread::sleep_for(std::chrono::milliseconds(1100));  // a capture time would differ
  }
  for (const char* f : {"image.png", "visibility.exr", "position.exr", "normal.exr"})
    EXPECT_EQ(slurp(root / "a" / f), slurp(root / "b" / f)) << f;
}

TEST(OutputSafety, NegativeSeedsAreRejected) {
  const auto r = runCli("render analytic -q --seed -1 --out /nonexistent/never");
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.err.find("--seed -1: must be an integer in [0, 18446744073709551615]"), std::string::npos) << r.err;
  EXPECT_EQ(runCli("render analytic -q --seed 1x --out /nonexistent/never").exitCode, 2);
}

}  // namespace
}  // namespace penumbra

namespace penumbra {
namespace {

constexpr bool kAsan = kAddressSanitizer;

TEST(ResourceLimits, TheLargestResolutionIsRefusedWithItsEstimate) {
  // 16384^2 needs about 29 GB (view samples alone: 48 B x 2^28 = 12 GiB) and ended in
  // "internal error: std::bad_alloc", exit 1. Now: refused before allocating.
  const fs::path root = test::freshTempDir("huge");
  const auto r = runCli("render analytic -q --resolution 16384x16384 --max-memory 8G --out " + q(root / "out"));
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_EQ(lineCount(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("--max-memory 8.00 GiB: the run needs about"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("view samples 12.0 GiB"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(root / "out"));
  const auto bad = runCli("render analytic -q --max-memory lots --out " + q(root / "out"));
  EXPECT_EQ(bad.exitCode, 2);
  EXPECT_NE(bad.err.find("--max-memory lots: expected a size"), std::string::npos) << bad.err;
}

TEST(ResourceLimits, StatsRecordTheEstimateAndTheMeasuredPeak) {
  const fs::path root = test::freshTempDir("stats");
  for (const char* args : {"analytic --algo hard", "two_objects --algo vsm --param sat=true --map-size 2048"}) {
    const auto r = runCli(std::string("render ") + args + " -q --out " + q(root / "out"));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    std::ifstream in(root / "out" / "stats.json");
    const auto m = nlohmann::json::parse(in)["memory"];
    const double estimate = m["estimate_bytes"].get<double>(), peak = m["peak_measured_bytes"].get<double>();
    EXPECT_GT(m["limit_bytes"].get<double>(), 0.0);
    EXPECT_TRUE(m["estimate_parts_bytes"].contains("view samples"));
    EXPECT_TRUE(m["estimate_parts_bytes"].contains("algorithms"));
    if (kAsan) continue;  // ASan's shadow memory and quarantine inflate the measured peak
    // Measured (Release): estimates 1.02-1.36 times the peak on a dozen runs.
    EXPECT_GE(estimate, 0.95 * peak) << args;
    EXPECT_LE(estimate, 2.0 * peak) << args;
  }
}

TEST(ResourceLimits, MoreThreadsThanCoresAreUsedSilentlyAndRecorded) {
  const fs::path root = test::freshTempDir("threads");
  const auto r = runCli("render analytic -q --threads 8 --resolution 64x48 --out " + q(root / "out"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(r.err, "") << "TBB warned under -q";
  std::ifstream in(root / "out" / "stats.json");
  EXPECT_EQ(nlohmann::json::parse(in)["threads"], 8);  // the count in effect (ThreadPool::threads)
  EXPECT_EQ(runCli("render analytic -q --threads 5000 --out " + q(root / "o2")).exitCode, 2);
}

}  // namespace
}  // namespace penumbra

namespace penumbra {
namespace {

TEST(OutputSafety, ReproducibleRunsGiveByteIdenticalDirectories) {
  const fs::path root = test::freshTempDir("reproducible");
  for (const char* d : {"a", "b"}) {
    const auto r = runCli("render analytic -q --reproducible --algo reference --param samples=16 --resolution 96x64 --out " +
                          q(root / d));
    ASSERT_EQ(r.exitCode, 0) << r.err;
  }
  const auto a = snapshot(root / "a"), b = snapshot(root / "b");
  EXPECT_EQ(a, b);
  EXPECT_EQ(a.count("stats.json"), 1u);
  EXPECT_EQ(a.at("stats.json").find("timings_ms"), std::string::npos);
  EXPECT_EQ(a.at("stats.json").find("rays_per_second"), std::string::npos);
  EXPECT_NE(a.at("stats.json").find("\"reproducible\": true"), std::string::npos);
  EXPECT_NE(a.at("stats.json").find("visibility_hash"), std::string::npos);
}

}  // namespace
}  // namespace penumbra
