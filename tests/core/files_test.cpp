// core/files.h and core/interrupt.h: writes that cannot lie, output directories
// that never mix two runs, stale temporaries, and interruption at safe points.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <sstream>
#include <string>

#include "penumbra/core/error.h"
#include "penumbra/core/files.h"
#include "penumbra/core/interrupt.h"
#include "penumbra/core/memory.h"
#include "penumbra/core/parallel.h"
#include "test_support.h"

namespace penumbra {
namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

/// Entries of `dir` whose names start with ".tmp-".
int temporariesIn(const fs::path& dir) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path().filename().string().rfind(".tmp-", 0) == 0;
  return n;
}

/// A process id that certainly belonged to a process that has exited.
pid_t deadPid() {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  int status = 0;
  ::waitpid(child, &status, 0);
  return child;
}

/// Lowers the file-size limit (as `ulimit -f` does) for the lifetime of the object;
/// writes past it fail with EFBIG, like a full disk.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    ::signal(SIGXFSZ, SIG_IGN);
    ::getrlimit(RLIMIT_FSIZE, &old_);
    rlimit r = old_;
    r.rlim_cur = bytes;
    ::setrlimit(RLIMIT_FSIZE, &r);
  }
  ~FileSizeLimit() { ::setrlimit(RLIMIT_FSIZE, &old_); }

 private:
  rlimit old_{};
};

TEST(AtomicWrite, WritesAndReplacesWholeFilesLeavingNoTemporary) {
  const fs::path dir = test::freshTempDir("write");
  writeFileAtomic(dir / "a.txt", std::string("first"));
  EXPECT_EQ(slurp(dir / "a.txt"), "first");
  writeFileAtomic(dir / "a.txt", std::string("second, longer"));
  EXPECT_EQ(slurp(dir / "a.txt"), "second, longer");
  EXPECT_EQ(temporariesIn(dir), 0);
  const fs::path t = temporaryPathFor(dir / "img.exr");
  EXPECT_EQ(t.parent_path(), dir);
  EXPECT_EQ(t.extension(), ".exr");  // image libraries pick the format from it
  EXPECT_EQ(t.filename().string().rfind(".tmp-" + std::to_string(::getpid()) + "-", 0), 0u);
}

TEST(AtomicWrite, AFullDiskThrowsAndKeepsThePreviousFile) {
  const fs::path dir = test::freshTempDir("full");
  writeFileAtomic(dir / "metrics.csv", std::string("old complete table\n"));
  const std::string big(256 * 1024, 'x');
  bool threw = false;
  {
    FileSizeLimit limit(64 * 1024);
    try {
      writeFileAtomic(dir / "metrics.csv", big);
    } catch (const InputError& e) {
      threw = true;
      EXPECT_NE(std::string(e.what()).find("metrics.csv: cannot write: File too large"), std::string::npos) << e.what();
    }
  }
  EXPECT_TRUE(threw);
  EXPECT_EQ(slurp(dir / "metrics.csv"), "old complete table\n");  // never a truncated file under the final name
  EXPECT_EQ(temporariesIn(dir), 0);
}

TEST(AtomicWrite, AnUncommittedAtomicFileIsRemovedAndAMissingOneCannotCommit) {
  const fs::path dir = test::freshTempDir("atomicfile");
  {
    AtomicFile f(dir / "x.png");
    std::ofstream(f.temporary()) << "partial";
    EXPECT_TRUE(fs::exists(f.temporary()));
  }  // e.g. the producer's close() failed and it threw
  EXPECT_TRUE(fs::is_empty(dir));
  AtomicFile g(dir / "y.png");
  EXPECT_THROW(g.commit(), InputError);  // the producer never created it
  EXPECT_FALSE(fs::exists(dir / "y.png"));
}

TEST(OutputDirectory, ACommittedRunReplacesThePreviousOneWhole) {
  const fs::path root = test::freshTempDir("swap");
  {
    OutputDirectory out(root / "run");
    EXPECT_FALSE(fs::exists(root / "run"));  // nothing at the final name until commit
    writeFileAtomic(out.staging() / "stats.json", std::string("{\"run\": 1}"));
    fs::create_directories(out.staging() / "truth");
    writeFileAtomic(out.staging() / "truth" / "old_only.txt", std::string("1"));
    out.commit();
  }
  EXPECT_TRUE(isCompleteOutputDirectory(root / "run"));
  EXPECT_EQ(slurp(root / "run" / "stats.json"), "{\"run\": 1}");
  {
    OutputDirectory out(root / "run");
    writeFileAtomic(out.staging() / "stats.json", std::string("{\"run\": 2}"));
    out.commit();
  }
  EXPECT_EQ(slurp(root / "run" / "stats.json"), "{\"run\": 2}");
  EXPECT_FALSE(fs::exists(root / "run" / "truth"));  // nothing of run 1 is left beside run 2
  EXPECT_EQ(temporariesIn(root), 0);
}

TEST(OutputDirectory, AFailedRunLeavesThePreviousRunUntouched) {
  const fs::path root = test::freshTempDir("fail");
  {
    OutputDirectory out(root / "run");
    writeFileAtomic(out.staging() / "stats.json", std::string("complete"));
    out.commit();
  }
  try {
    OutputDirectory out(root / "run");
    writeFileAtomic(out.staging() / "image.png", std::string("new"));
    throw InputError("an error found late in the run");
  } catch (const InputError&) {
  }
  EXPECT_EQ(slurp(root / "run" / "stats.json"), "complete");
  EXPECT_FALSE(fs::exists(root / "run" / "image.png"));
  EXPECT_EQ(temporariesIn(root), 0);  // the staging directory is gone
}

TEST(OutputDirectory, RefusesDirectoriesItDoesNotOwn) {
  const fs::path root = test::freshTempDir("refuse");
  fs::create_directories(root / "mine");
  test::writeFile(root / "mine" / "thesis.tex", "precious");
  EXPECT_THROW(OutputDirectory(root / "mine"), InputError);
  EXPECT_EQ(slurp(root / "mine" / "thesis.tex"), "precious");
  test::writeFile(root / "file", "x");
  EXPECT_THROW(OutputDirectory(root / "file"), InputError);
  // The working directory, or one that contains it, is never swapped away.
  const fs::path cwd = fs::current_path();
  fs::create_directories(root / "work" / "sub");
  fs::current_path(root / "work" / "sub");
  EXPECT_THROW(OutputDirectory(root / "work"), InputError);
  EXPECT_THROW(OutputDirectory("."), InputError);
  fs::current_path(cwd);
  // Empty directories and the output of versions without the marker are replaced.
  fs::create_directories(root / "empty");
  EXPECT_NO_THROW(OutputDirectory(root / "empty"));
  fs::create_directories(root / "legacy" / "truth" / "frame_0000");
  for (const char* f : {"stats.json", "metrics.csv", "sheet.png", "truth/frame_0000/image.png", "truth/error_L1.png"})
    test::writeFile(root / "legacy" / f, "x");
  OutputDirectory legacy(root / "legacy");
  legacy.commit();
  EXPECT_TRUE(isCompleteOutputDirectory(root / "legacy"));
  EXPECT_FALSE(fs::exists(root / "legacy" / "metrics.csv"));
}

TEST(OutputDirectory, ShownPathsNameTheFinalDirectory) {
  const fs::path root = test::freshTempDir("shown");
  OutputDirectory out(root / "run");
  EXPECT_EQ(out.shownPath(out.staging() / "truth" / "image.png"), root / "run" / "truth" / "image.png");
  EXPECT_EQ(out.shownPath(root / "elsewhere"), root / "elsewhere");
}

TEST(StaleTemporaries, OnlyThoseOfDeadProcessesAreRemoved) {
  const fs::path dir = test::freshTempDir("stale");
  const std::string dead = std::to_string(deadPid());
  test::writeFile(dir / (".tmp-" + dead + "-0-image.png"), "x");
  fs::create_directories(dir / (".tmp-" + dead + "-3-out") / "truth");
  test::writeFile(dir / (".tmp-" + std::to_string(::getpid()) + "-0-mine.exr"), "x");  // ours: alive
  test::writeFile(dir / ".tmp-1-0-init.txt", "x");                                     // pid 1 is alive
  test::writeFile(dir / ".tmp-probe-12", "x");                                         // not ".tmp-<pid>-"
  test::writeFile(dir / "stats.json", "x");
  EXPECT_EQ(removeStaleTemporaries(dir), 2u);
  EXPECT_FALSE(fs::exists(dir / (".tmp-" + dead + "-0-image.png")));
  EXPECT_FALSE(fs::exists(dir / (".tmp-" + dead + "-3-out")));
  EXPECT_EQ(temporariesIn(dir), 3);
  EXPECT_TRUE(fs::exists(dir / "stats.json"));
}

TEST(StaleTemporaries, AKilledRunsStagingIsRemovedByTheNextRunThere) {
  const fs::path root = test::freshTempDir("killed");
  const fs::path staging = root / (".tmp-" + std::to_string(deadPid()) + "-0-run");
  fs::create_directories(staging / "truth");
  test::writeFile(staging / "truth" / "image.png", "from the killed run");
  OutputDirectory out(root / "run");
  EXPECT_FALSE(fs::exists(staging));
}

class Interruption : public ::testing::Test {
 protected:
  void TearDown() override { clearInterrupt(); }
};

TEST_F(Interruption, SafePointsThrowOnceASignalIsPending) {
  EXPECT_EQ(pendingInterrupt(), 0);
  EXPECT_NO_THROW(checkInterrupt());
  requestInterrupt(SIGTERM);
  EXPECT_EQ(pendingInterrupt(), SIGTERM);
  try {
    checkInterrupt();
    ADD_FAILURE() << "no Interrupted";
  } catch (const Interrupted& e) {
    EXPECT_EQ(e.signal(), SIGTERM);
    EXPECT_STREQ(e.what(), "interrupted by SIGTERM");
  }
  EXPECT_EQ(interruptExitCode(SIGINT), 130);
  EXPECT_EQ(interruptExitCode(SIGTERM), 143);
}

TEST_F(Interruption, ParallelLoopsStopAndRethrowInTheCaller) {
  ThreadPool pool(2);
  std::atomic<int> ran{0};
  EXPECT_THROW(pool.execute([&] {
    parallelFor(0, 100000, 1, [&](std::size_t i) {
      if (i == 10) requestInterrupt(SIGINT);
      ran.fetch_add(1);
    });
  }),
               Interrupted);
  EXPECT_LT(ran.load(), 100000);  // the loop stopped early
}

TEST_F(Interruption, AnInterruptedRunWritesNothingAndReplacesNothing) {
  const fs::path root = test::freshTempDir("interrupted");
  {
    OutputDirectory out(root / "run");
    writeFileAtomic(out.staging() / "stats.json", std::string("previous"));
    out.commit();
  }
  EXPECT_THROW(
      {
        OutputDirectory out(root / "run");
        writeFileAtomic(out.staging() / "a.txt", std::string("a"));
        requestInterrupt(SIGINT);
        writeFileAtomic(out.staging() / "b.txt", std::string("b"));
        out.commit();
      },
      Interrupted);
  clearInterrupt();
  EXPECT_EQ(slurp(root / "run" / "stats.json"), "previous");
  EXPECT_EQ(temporariesIn(root), 0);
  requestInterrupt(SIGINT);
  EXPECT_THROW(OutputDirectory(root / "other"), Interrupted);  // nothing is even created
  EXPECT_FALSE(fs::exists(root / "other"));
}

TEST_F(Interruption, RealSignalsSetTheFlag) {
  installInterruptHandlers();
  ::raise(SIGINT);
  EXPECT_EQ(pendingInterrupt(), SIGINT);
  EXPECT_THROW(checkInterrupt(), Interrupted);
}

}  // namespace
}  // namespace penumbra

namespace penumbra {
namespace {

TEST(Memory, SizesParseAndPrintInBinaryUnits) {
  EXPECT_EQ(parseByteSize("8G"), std::optional<std::uint64_t>(8ull << 30));
  EXPECT_EQ(parseByteSize("512m"), std::optional<std::uint64_t>(512ull << 20));
  EXPECT_EQ(parseByteSize("1.5GiB"), std::optional<std::uint64_t>(3ull << 29));
  EXPECT_EQ(parseByteSize("2000"), std::optional<std::uint64_t>(2000));
  EXPECT_EQ(parseByteSize("100%"), std::optional<std::uint64_t>(physicalMemoryBytes()));
  for (const char* bad : {"", "G", "-1G", "0", "12x", "101%", "1e3", "8 G"}) EXPECT_FALSE(parseByteSize(bad)) << bad;
  EXPECT_EQ(formatBytes(100), "100 B");
  EXPECT_EQ(formatBytes(3ull << 29), "1.50 GiB");
  EXPECT_EQ(formatBytes(312ull << 20), "312 MiB");
  EXPECT_GT(defaultMemoryLimit(), 0u);
  EXPECT_LE(defaultMemoryLimit(), physicalMemoryBytes());
  EXPECT_GT(peakResidentBytes(), 0u);
  EXPECT_GT(currentResidentBytes(), 0u);
}

}  // namespace
}  // namespace penumbra

namespace penumbra {
namespace {

TEST(OutputDirectory, ParentsCreatedForARunThatFailsAreRemoved) {
  const fs::path root = test::freshTempDir("parents");
  { OutputDirectory out(root / "a" / "b" / "run"); }
  EXPECT_TRUE(fs::is_empty(root));
  {
    OutputDirectory out(root / "a" / "b" / "run");
    out.commit();
  }
  EXPECT_TRUE(isCompleteOutputDirectory(root / "a" / "b" / "run"));
}

}  // namespace
}  // namespace penumbra
