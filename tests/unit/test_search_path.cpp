// The config search path (shared/config/search_path.hpp, issue 18 §2): names resolve through
// --config-path / SAI_CONFIG_PATH before /etc/sai and the source tree; errors list what exists.
// The data search path likewise (--data-dir / SAI_DATA_DIR before the checkout's data).
#include "shared/config/search_path.hpp"

#include <gtest/gtest.h>

#include <unistd.h>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>

namespace sai::config {
namespace {
namespace fs = std::filesystem;

class SearchPathTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/sai-search-path-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    tmp_ = tmpl;
    ::unsetenv("SAI_CONFIG_PATH");
    set_search_path_override("");
  }
  void TearDown() override {
    ::unsetenv("SAI_CONFIG_PATH");
    set_search_path_override("");
    fs::remove_all(tmp_);
  }
  fs::path write(const fs::path& rel, const std::string& text) {
    const fs::path p = tmp_ / rel;
    fs::create_directories(p.parent_path());
    std::ofstream(p) << text;
    return p;
  }
  fs::path tmp_;
};

const fs::path kSourceConfig = fs::path(SAI_CONFIG_DIR);

TEST_F(SearchPathTest, TestBinaryRunsFromTheBuildTreeAndSeesTheSourceConfig) {
  EXPECT_TRUE(running_from_build_tree());
  auto p = resolve_config("robots", "jaco2");
  ASSERT_TRUE(p.has_value()) << p.error().message;
  EXPECT_TRUE(fs::equivalent(*p, kSourceConfig / "robots" / "jaco2.yaml"));
  auto g = find_config_file("host/gateway.yaml");
  ASSERT_TRUE(g.has_value()) << g.error().message;
  EXPECT_TRUE(fs::equivalent(*g, kSourceConfig / "host" / "gateway.yaml"));
  const auto dirs = search_path();
  ASSERT_FALSE(dirs.empty());
  EXPECT_EQ(dirs.back().origin, "source tree");
}

TEST_F(SearchPathTest, EnvFolderComesFirstFileByFile) {
  const fs::path mine = write("a/robots/jaco2.yaml", "name: mine\n");
  write("b/robots/extra.yaml", "name: extra\n");
  const std::string env =
      (tmp_ / "a").string() + ":" + (tmp_ / "missing").string() + ":" + (tmp_ / "b").string();
  ::setenv("SAI_CONFIG_PATH", env.c_str(), 1);
  auto p = resolve_config("robots", "jaco2");
  ASSERT_TRUE(p.has_value()) << p.error().message;
  EXPECT_EQ(*p, mine);
  auto e = resolve_config("robots", "extra");
  ASSERT_TRUE(e.has_value()) << e.error().message;
  EXPECT_EQ(*e, tmp_ / "b/robots/extra.yaml");
  // Files the env folders lack still come from further down the path.
  auto panda = resolve_config("robots", "panda");
  ASSERT_TRUE(panda.has_value()) << panda.error().message;
  EXPECT_TRUE(fs::equivalent(*panda, kSourceConfig / "robots" / "panda.yaml"));
  const auto dirs = search_path();
  ASSERT_GE(dirs.size(), 2u);
  EXPECT_EQ(dirs[0].dir, tmp_ / "a");
  EXPECT_EQ(dirs[0].origin, "SAI_CONFIG_PATH");
  EXPECT_EQ(dirs[1].dir, tmp_ / "b");  // the missing folder is left out
}

TEST_F(SearchPathTest, OverrideReplacesTheEnv) {
  write("env/robots/r.yaml", "name: env\n");
  const fs::path flag = write("flag/robots/r.yaml", "name: flag\n");
  ::setenv("SAI_CONFIG_PATH", (tmp_ / "env").c_str(), 1);
  set_search_path_override((tmp_ / "flag").string());
  auto p = resolve_config("robots", "r");
  ASSERT_TRUE(p.has_value()) << p.error().message;
  EXPECT_EQ(*p, flag);
  EXPECT_EQ(search_path()[0].origin, "--config-path");
  set_search_path_override("");
  EXPECT_EQ(*resolve_config("robots", "r"), tmp_ / "env/robots/r.yaml");
}

TEST_F(SearchPathTest, UnknownNameListsTheKnownOnesAndTheFolders) {
  auto p = resolve_config("robots", "jaco3");
  ASSERT_FALSE(p.has_value());
  EXPECT_EQ(p.error().code, ErrorCode::kNotFound);
  const std::string& m = p.error().message;
  EXPECT_NE(m.find("no robots named 'jaco3'"), std::string::npos) << m;
  EXPECT_NE(m.find("known: jaco2, movo, panda"), std::string::npos) << m;
  EXPECT_NE(m.find(kSourceConfig.lexically_normal().string()), std::string::npos) << m;
}

TEST_F(SearchPathTest, PathsAreUsedAsGiven) {
  const fs::path f = write("x/my_robot.yaml", "name: x\n");
  auto p = resolve_config("robots", f.string());
  ASSERT_TRUE(p.has_value()) << p.error().message;
  EXPECT_EQ(*p, f);
  auto missing = resolve_config("robots", (tmp_ / "nope.yaml").string());
  ASSERT_FALSE(missing.has_value());
  EXPECT_NE(missing.error().message.find("nope.yaml' does not exist"), std::string::npos)
      << missing.error().message;
  // A path-like argument is never looked up as a name.
  auto rel = resolve_config("robots", "robots/jaco2");
  ASSERT_FALSE(rel.has_value());
  auto empty = resolve_config("robots", "");
  ASSERT_FALSE(empty.has_value());
  EXPECT_EQ(empty.error().code, ErrorCode::kInvalidArgument);
}

TEST_F(SearchPathTest, MissingFileNamesEveryFolderSearched) {
  ::setenv("SAI_CONFIG_PATH", tmp_.c_str(), 1);
  auto g = find_config_file("host/nothing.yaml");
  ASSERT_FALSE(g.has_value());
  EXPECT_NE(g.error().message.find(tmp_.string() + " (SAI_CONFIG_PATH)"), std::string::npos)
      << g.error().message;
  EXPECT_NE(g.error().message.find("(source tree)"), std::string::npos) << g.error().message;
}

TEST_F(SearchPathTest, ConfigRootIsTheFirstFolderWithTheKind) {
  write("r/liquids/water.yaml", "name: water\n");
  ::setenv("SAI_CONFIG_PATH", (tmp_ / "r").c_str(), 1);
  auto r = find_config_root("liquids");
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_EQ(*r, tmp_ / "r");
  auto c = find_config_root("containers");
  ASSERT_TRUE(c.has_value()) << c.error().message;
  EXPECT_TRUE(fs::equivalent(*c, kSourceConfig));
}

// The data search path: --data-dir, else SAI_DATA_DIR, then (from the build tree) the checkout's
// ../shared/data; the installed case (<prefix>/share/sai/data) is tests/deploy/test_install.py's.
class DataSearchPathTest : public SearchPathTest {
 protected:
  void SetUp() override {
    SearchPathTest::SetUp();
    if (const char* old = std::getenv("SAI_DATA_DIR")) saved_ = old;
    ::unsetenv("SAI_DATA_DIR");
    set_data_dir_override("");
  }
  void TearDown() override {
    set_data_dir_override("");
    if (saved_) {
      ::setenv("SAI_DATA_DIR", saved_->c_str(), 1);
    } else {
      ::unsetenv("SAI_DATA_DIR");
    }
    SearchPathTest::TearDown();
  }
  std::optional<std::string> saved_;
};

TEST_F(DataSearchPathTest, FromTheBuildTreeTheCheckoutsDataFolderIsLast) {
  const auto dirs = data_search_path();
  ASSERT_EQ(dirs.size(), 1u);
  EXPECT_EQ(dirs[0].origin, "build tree default");
  EXPECT_EQ(dirs[0].dir, fs::path(SAI_DEFAULT_DATA_DIR).lexically_normal());
  // No prefix folder: the test binary is not installed.
  EXPECT_FALSE(install_prefix().has_value());
}

TEST_F(DataSearchPathTest, EnvFolderComesFirstFileByFile) {
  const fs::path mine = write("d/letters2d/csv/Q.csv", "demo,t,x,y\n0,0,0,0\n");
  ::setenv("SAI_DATA_DIR", (tmp_ / "d").c_str(), 1);
  auto q = find_data_file("letters2d/csv/Q.csv");
  ASSERT_TRUE(q.has_value()) << q.error().message;
  EXPECT_EQ(*q, mine);
  const auto dirs = data_search_path();
  ASSERT_EQ(dirs.size(), 2u);
  EXPECT_EQ(dirs[0].origin, "SAI_DATA_DIR");
  EXPECT_EQ(dirs[1].origin, "build tree default");
}

TEST_F(DataSearchPathTest, FlagReplacesTheEnv) {
  write("env/x.csv", "env\n");
  const fs::path flag = write("flag/x.csv", "flag\n");
  ::setenv("SAI_DATA_DIR", (tmp_ / "env").c_str(), 1);
  set_data_dir_override((tmp_ / "flag").string());
  auto x = find_data_file("x.csv");
  ASSERT_TRUE(x.has_value()) << x.error().message;
  EXPECT_EQ(*x, flag);
  EXPECT_EQ(data_search_path()[0].origin, "--data-dir");
  set_data_dir_override("");
  EXPECT_EQ(*find_data_file("x.csv"), tmp_ / "env/x.csv");
}

TEST_F(DataSearchPathTest, MissingFileNamesEveryFolderAlsoOnesThatDoNotExist) {
  ::setenv("SAI_DATA_DIR", (tmp_ / "typo").c_str(), 1);
  auto f = find_data_file("letters2d/csv/none.csv");
  ASSERT_FALSE(f.has_value());
  EXPECT_EQ(f.error().code, ErrorCode::kNotFound);
  const std::string& m = f.error().message;
  EXPECT_NE(m.find("no data file 'letters2d/csv/none.csv'"), std::string::npos) << m;
  EXPECT_NE(m.find((tmp_ / "typo").string() + " (SAI_DATA_DIR; does not exist)"), std::string::npos)
      << m;
  EXPECT_NE(
      m.find(fs::path(SAI_DEFAULT_DATA_DIR).lexically_normal().string() + " (build tree default"),
      std::string::npos)
      << m;
}

}  // namespace
}  // namespace sai::config
