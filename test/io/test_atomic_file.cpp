// The atomic writer survives being killed mid-write: the old file stays intact.
#include "multicam_localization/io/atomic_file.hpp"

#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <sstream>
#include <thread>

namespace {

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string fresh_dir() {
  std::string tmpl = std::string(::testing::TempDir()) + "/mcl_atomic_XXXXXX";
  return mkdtemp(tmpl.data());
}

}  // namespace

TEST(AtomicFile, WritesAndKeepsBackup) {
  const std::string path = fresh_dir() + "/calib.yaml";
  mcl::io::write_file_atomically(path, std::string("first\n"));
  EXPECT_EQ(slurp(path), "first\n");
  mcl::io::write_file_atomically(path, std::string("second\n"));
  EXPECT_EQ(slurp(path), "second\n");
  EXPECT_EQ(slurp(path + ".bak"), "first\n");
}

TEST(AtomicFile, WriterThatThrowsChangesNothing) {
  const std::string path = fresh_dir() + "/calib.yaml";
  mcl::io::write_file_atomically(path, std::string("good\n"));
  EXPECT_THROW(mcl::io::write_file_atomically(path,
                                              [](std::ostream& out) {
                                                out << "partial";
                                                throw std::runtime_error("calibration failed");
                                              }),
               std::runtime_error);
  EXPECT_EQ(slurp(path), "good\n");
}

TEST(AtomicFile, UnwritableDirectoryIsAClearError) {
  try {
    mcl::io::write_file_atomically("/nonexistent_dir/x.yaml", std::string("x"));
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent_dir/x.yaml"), std::string::npos);
  }
}

TEST(AtomicFile, KilledWriterLeavesOldFileIntact) {
  const std::string dir = fresh_dir();
  const std::string path = dir + "/calib.yaml";
  const std::string old_content(100000, 'A');
  mcl::io::write_file_atomically(path, old_content);

  int ready[2];
  ASSERT_EQ(pipe(ready), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // The child writes a large new version slowly and announces when it is half way through.
    mcl::io::write_file_atomically(path, [&](std::ostream& out) {
      for (int i = 0; i < 1000; ++i) {
        out << std::string(1000, 'B');
        out.flush();
        if (i == 500) {
          const char c = 'x';
          (void)!write(ready[1], &c, 1);
        }
        if (i > 500) usleep(10000);
      }
    });
    _exit(0);
  }
  char c;
  ASSERT_EQ(read(ready[0], &c, 1), 1);
  // The child has written half of the new content into its temp file when it is killed.
  ASSERT_EQ(kill(child, SIGKILL), 0);
  int status = 0;
  waitpid(child, &status, 0);
  EXPECT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(slurp(path), old_content);
  close(ready[0]);
  close(ready[1]);
  // And a later write still succeeds (the stale temp file does not get in the way).
  mcl::io::write_file_atomically(path, std::string("new\n"));
  EXPECT_EQ(slurp(path), "new\n");
  EXPECT_EQ(slurp(path + ".bak"), old_content);
}
