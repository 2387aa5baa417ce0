// The shared helpers of the host tools that every writer and long command uses: atomic whole-file writes
// (unique temporaries, nothing left behind on a failed write or rename, concurrent writers of one output
// each leave a whole file), the progress line's text, and a failed run in a batch becoming a row whose
// status says why (kept through the sweep table's writer and reader).
#include <dirent.h>
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "retro_tools/atomic_file.hpp"
#include "retro_tools/batch_run.hpp"
#include "retro_tools/progress.hpp"
#include "retro_tools/sweep_table.hpp"

namespace {

using retro::tools::write_file_atomically;

std::string fresh_dir(const std::string& name) {
  const std::string d = ::testing::TempDir() + "retro_tools_common_" + name;
  (void)std::system(("rm -rf '" + d + "'").c_str());
  EXPECT_EQ(::mkdir(d.c_str(), 0755), 0) << d;
  return d;
}

std::set<std::string> entries(const std::string& dir) {
  std::set<std::string> out;
  DIR* d = ::opendir(dir.c_str());
  if (d == nullptr) return out;
  while (const dirent* e = ::readdir(d))
    if (std::string(e->d_name) != "." && std::string(e->d_name) != "..") out.insert(e->d_name);
  ::closedir(d);
  return out;
}

std::string read_all(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

TEST(AtomicFile, WritesTheContentWithTheUmaskModeAndLeavesNoTemporary) {
  const std::string dir = fresh_dir("plain"), out = dir + "/table.csv";
  ASSERT_EQ(write_file_atomically(out, "a,b\n1,2\n"), "");
  EXPECT_EQ(read_all(out), "a,b\n1,2\n");
  ASSERT_EQ(write_file_atomically(out, "replaced\n"), "");
  EXPECT_EQ(read_all(out), "replaced\n");
  EXPECT_EQ(entries(dir), std::set<std::string>{"table.csv"});
  struct stat st{};
  ASSERT_EQ(::stat(out.c_str(), &st), 0);
  const mode_t mask = ::umask(022);
  ::umask(mask);
  EXPECT_EQ(st.st_mode & 0777, 0666u & ~mask);  // as std::ofstream would create it, not mkstemp's 0600
}

TEST(AtomicFile, AFailedWriteLeavesTheOldOutputAndNoTemporary) {
  const std::string dir = fresh_dir("efbig"), out = dir + "/big.csv";
  ASSERT_EQ(write_file_atomically(out, "old\n"), "");
  // in a child: a file size limit makes write() fail with EFBIG part way through
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    std::signal(SIGXFSZ, SIG_IGN);
    rlimit lim{4096, 4096};
    ::setrlimit(RLIMIT_FSIZE, &lim);
    const std::string err = write_file_atomically(out, std::string(1 << 20, 'x'));
    ::_exit(err.find(out + ": write failed") == 0 ? 0 : 3);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "the error names the output and the failed write";
  EXPECT_EQ(read_all(out), "old\n");
  EXPECT_EQ(entries(dir), std::set<std::string>{"big.csv"});
}

TEST(AtomicFile, AFailedRenameOrAMissingDirectoryLeavesNothing) {
  const std::string dir = fresh_dir("rename");
  ASSERT_EQ(::mkdir((dir + "/occupied").c_str(), 0755), 0);
  ::close(::creat((dir + "/occupied/x").c_str(), 0644));  // a non-empty directory cannot be renamed over
  const std::string err = write_file_atomically(dir + "/occupied", "data");
  EXPECT_NE(err.find(dir + "/occupied: cannot rename"), std::string::npos) << err;
  EXPECT_EQ(entries(dir), std::set<std::string>{"occupied"});
  const std::string missing = write_file_atomically(dir + "/no/such/dir/t.csv", "data");
  EXPECT_EQ(missing.find(dir + "/no/such/dir/t.csv: cannot write"), 0u) << missing;
  retro::tools::AtomicFile f(dir + "/discarded.csv");
  ASSERT_TRUE(f.write("partial"));
  EXPECT_EQ(entries(dir).size(), 2u);  // the temporary, hidden
  f.discard();
  EXPECT_EQ(entries(dir), std::set<std::string>{"occupied"});
}

// Writers of the same output never share a temporary: a reader always sees one writer's whole content.
TEST(AtomicFile, ConcurrentWritersOfOneOutputEachLeaveAWholeFile) {
  const std::string dir = fresh_dir("concurrent"), out = dir + "/shared.csv";
  constexpr int kWriters = 4, kRounds = 30;
  std::vector<std::string> contents;
  for (int w = 0; w < kWriters; ++w) contents.push_back(std::string(100000 + w, static_cast<char>('a' + w)) + "\n");
  ASSERT_EQ(write_file_atomically(out, contents[0]), "");
  std::atomic<bool> stop{false};
  std::atomic<int> failures{0}, reads{0}, torn{0};
  std::vector<std::thread> writers;
  for (int w = 0; w < kWriters; ++w)
    writers.emplace_back([&, w] {
      for (int r = 0; r < kRounds; ++r)
        if (!write_file_atomically(out, contents[static_cast<std::size_t>(w)]).empty()) ++failures;
    });
  std::thread reader([&] {
    while (!stop.load()) {
      const std::string s = read_all(out);
      ++reads;
      bool whole = false;
      for (const auto& c : contents) whole = whole || s == c;
      if (!whole) ++torn;
    }
  });
  for (auto& t : writers) t.join();
  stop.store(true);
  reader.join();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_GT(reads.load(), 0);
  EXPECT_EQ(torn.load(), 0) << "a reader saw a mixed or partial file";
  EXPECT_EQ(entries(dir), std::set<std::string>{"shared.csv"});
}

TEST(ProgressLine, SaysDoneOfTotalRateAndTimeLeft) {
  const retro::tools::ProgressLine p("retro sweep", "runs", 40, false);
  EXPECT_EQ(p.text(12, 3.0), "retro sweep: 12/40 runs (30%), 3.0 s elapsed, 4 runs/s, about 7 s left");
  EXPECT_EQ(p.text(0, 0.5), "retro sweep: 0/40 runs (0%), 0.5 s elapsed, 0 runs/s, time left not known yet");
  EXPECT_EQ(p.text(40, 10.0), "retro sweep: 40/40 runs (100%), 10.0 s elapsed, 4 runs/s");
  const retro::tools::ProgressLine open_ended("retro fit-gmm", "iterations", 0, false);
  EXPECT_EQ(open_ended.text(5, 2.0), "retro fit-gmm: 5 iterations, 2.0 s elapsed, 2.5 iterations/s");
}

TEST(BatchRun, AFailedRunIsARowWithItsStatusThroughTheTable) {
  retro::tools::BatchJob bad;
  bad.name = "random#3";
  bad.method = retro::control::Method::retro_paper;
  std::vector<retro::tools::ThrowSummary> out;
  const std::string err = retro::tools::run_batch({bad}, 1, out);
  EXPECT_EQ(err, "random#3: no configuration");
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(retro::tools::is_failed_run(out[0]));
  EXPECT_EQ(out[0].status, "run_failed: no configuration");
  EXPECT_EQ(out[0].method, "retro_paper");
  retro::tools::SweepRow row;
  row.job = 7;
  row.summary = out[0];
  const std::string dir = fresh_dir("failed_row"), path = dir + "/t.csv";
  ASSERT_EQ(retro::tools::write_sweep_table(path, {row}, "throws=1 jobs=8"), "");
  std::vector<retro::tools::SweepRow> back;
  std::string params;
  ASSERT_EQ(retro::tools::read_sweep_table(path, back, &params), "");
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].job, 7u);
  EXPECT_EQ(back[0].summary.status, "run_failed: no configuration");
  EXPECT_EQ(params, "throws=1 jobs=8");
}

}  // namespace
