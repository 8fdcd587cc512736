// sai::io::AtomicFile (issue 13 §3): the target holds the old bytes or all the new ones, never a
// part; failures (a write over the file size limit, a folder that does not exist, an existing
// file with overwrite off) leave the target untouched and no temporary file behind.
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "shared/io/atomic_file.hpp"
#include "support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using namespace sai;

std::string read_all(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Entries of `dir` other than the ones named.
int stray_entries(const fs::path& dir, std::initializer_list<std::string> expected) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    bool known = false;
    for (const auto& x : expected) known = known || e.path().filename() == x;
    if (!known) ++n;
  }
  return n;
}

class AtomicFileTest : public test::TempDirTest {
 protected:
  AtomicFileTest() : TempDirTest("atomic") {}
  void SetUp() override {
    TempDirTest::SetUp();
    fs::create_directories(dir_);
  }
};

TEST_F(AtomicFileTest, WritesTheWholeFileAndLeavesNoTemporary) {
  const auto f = dir_ / "a.txt";
  ASSERT_TRUE(io::write_file_atomic(f, "hello\n").has_value());
  EXPECT_EQ(read_all(f), "hello\n");
  ASSERT_TRUE(io::write_file_atomic(f, "replaced\n").has_value());
  EXPECT_EQ(read_all(f), "replaced\n");
  EXPECT_EQ(stray_entries(dir_, {"a.txt"}), 0);
}

TEST_F(AtomicFileTest, StreamedWritesAppearOnlyOnCommit) {
  const auto f = dir_ / "stream.csv";
  ASSERT_TRUE(io::write_file_atomic(f, "old\n").has_value());
  auto w = io::AtomicFile::create(f);
  ASSERT_TRUE(w.has_value()) << w.error().message;
  for (int i = 0; i < 1000; ++i) ASSERT_TRUE(w->write(std::to_string(i) + "\n").has_value());
  EXPECT_EQ(read_all(f), "old\n");                // a reader still sees the old file
  EXPECT_EQ(w->temp_path().parent_path(), dir_);  // the temporary file is beside the target
  ASSERT_TRUE(w->commit().has_value());
  const std::string s = read_all(f);
  EXPECT_EQ(s.substr(0, 4), "0\n1\n");
  EXPECT_EQ(s.substr(s.size() - 4), "999\n");
  EXPECT_EQ(stray_entries(dir_, {"stream.csv"}), 0);
}

TEST_F(AtomicFileTest, AbandonedWriteLeavesTheTargetUntouched) {
  const auto f = dir_ / "keep.txt";
  ASSERT_TRUE(io::write_file_atomic(f, "keep\n").has_value());
  {
    auto w = io::AtomicFile::create(f);
    ASSERT_TRUE(w.has_value());
    ASSERT_TRUE(w->write("half").has_value());
  }  // destroyed without commit (an error path, an exception)
  EXPECT_EQ(read_all(f), "keep\n");
  EXPECT_EQ(stray_entries(dir_, {"keep.txt"}), 0);
}

TEST_F(AtomicFileTest, ModeIsSetAtCreationWhateverTheUmask) {
  const mode_t old = ::umask(0);  // the race the old chmod-after-write had: 0666 first
  const auto f = dir_ / "secret.key";
  auto r = io::write_file_atomic(f, "k\n", {0600, true});
  ::umask(old);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  struct stat st {};
  ASSERT_EQ(::stat(f.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
}

TEST_F(AtomicFileTest, NoOverwriteRefusesAnExistingFile) {
  const auto f = dir_ / "once.txt";
  ASSERT_TRUE(io::write_file_atomic(f, "first\n", {0644, false}).has_value());
  auto r = io::write_file_atomic(f, "second\n", {0644, false});
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("exists"), std::string::npos) << r.error().message;
  EXPECT_EQ(read_all(f), "first\n");
  EXPECT_EQ(stray_entries(dir_, {"once.txt"}), 0);
}

TEST_F(AtomicFileTest, MissingFolderIsAClearError) {
  auto r = io::write_file_atomic(dir_ / "no" / "such" / "x.txt", "x");
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, ErrorCode::kIo);
  EXPECT_NE(r.error().message.find((dir_ / "no" / "such").string()), std::string::npos)
      << r.error().message;
}

// A write that fails half way (the file size limit stands in for a full disk: it fails the
// write(2) with EFBIG, also for root): the error is reported, the old file is intact, and the
// partial temporary file is gone.
TEST_F(AtomicFileTest, FailedWriteKeepsTheOldFileAndRemovesThePartialOne) {
  const auto f = dir_ / "model.yaml";
  ASSERT_TRUE(io::write_file_atomic(f, "old model\n").has_value());
  struct rlimit saved {};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &saved), 0);
  auto* old_handler = std::signal(SIGXFSZ, SIG_IGN);
  struct rlimit small = saved;
  small.rlim_cur = 4096;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  auto w = io::AtomicFile::create(f);
  Result<void> wr;
  bool created = w.has_value();
  if (created) wr = w->write(std::string(64 * 1024, 'x'));
  ::setrlimit(RLIMIT_FSIZE, &saved);
  std::signal(SIGXFSZ, old_handler);
  ASSERT_TRUE(created) << w.error().message;
  ASSERT_FALSE(wr.has_value()) << "a write past RLIMIT_FSIZE succeeded";
  EXPECT_NE(wr.error().message.find("model.yaml"), std::string::npos) << wr.error().message;
  // Later writes and the commit fail with the first error; nothing reaches the target.
  EXPECT_FALSE(w->write("more").has_value());
  EXPECT_FALSE(w->commit().has_value());
  EXPECT_EQ(read_all(f), "old model\n");
  EXPECT_EQ(stray_entries(dir_, {"model.yaml"}), 0);
}

TEST_F(AtomicFileTest, DirectoryIsReplacedAsAWhole) {
  const auto target = dir_ / "models";
  auto s1 = io::stage_directory(target);
  ASSERT_TRUE(s1.has_value()) << s1.error().message;
  ASSERT_TRUE(io::write_file_atomic(*s1 / "a.hsmm.yaml", "a1").has_value());
  ASSERT_TRUE(io::write_file_atomic(*s1 / "b.hsmm.yaml", "b1").has_value());
  EXPECT_FALSE(fs::exists(target));  // nothing visible before the commit
  ASSERT_TRUE(io::commit_directory(*s1, target).has_value());
  EXPECT_EQ(read_all(target / "a.hsmm.yaml"), "a1");
  // A second set with other members replaces the first completely.
  auto s2 = io::stage_directory(target);
  ASSERT_TRUE(s2.has_value());
  ASSERT_TRUE(io::write_file_atomic(*s2 / "c.hsmm.yaml", "c2").has_value());
  EXPECT_EQ(read_all(target / "b.hsmm.yaml"), "b1");
  ASSERT_TRUE(io::commit_directory(*s2, target).has_value());
  EXPECT_EQ(read_all(target / "c.hsmm.yaml"), "c2");
  EXPECT_FALSE(fs::exists(target / "a.hsmm.yaml"));
  EXPECT_FALSE(fs::exists(target / "b.hsmm.yaml"));
  EXPECT_EQ(stray_entries(dir_, {"models"}), 0);  // staging and old folders are gone
  struct stat st {};
  ASSERT_EQ(::stat(target.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0755u);
}

TEST_F(AtomicFileTest, DirectoryCommitOntoAFileFailsAndCleansUp) {
  const auto target = dir_ / "models";
  ASSERT_TRUE(io::write_file_atomic(target, "not a folder").has_value());
  auto s = io::stage_directory(target);
  ASSERT_TRUE(s.has_value());
  ASSERT_TRUE(io::write_file_atomic(*s / "a.hsmm.yaml", "a").has_value());
  auto r = io::commit_directory(*s, target);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(read_all(target), "not a folder");
  EXPECT_EQ(stray_entries(dir_, {"models"}), 0);
}

}  // namespace
