// CURVE key files (issue 13 §2 "Keys"): secret keys are 0600 from creation whatever the umask,
// an existing pair is never overwritten without force, a group/world-readable secret key is
// refused with the chmod to run, and the default keys folder is never the current folder.
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>

#include <gtest/gtest.h>

#include "proto/curve_keys.hpp"
#include "support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using namespace sai;

class CurveKeys : public test::TempDirTest {
 protected:
  CurveKeys() : TempDirTest("keys") {}
};

mode_t mode_of(const fs::path& p) {
  struct stat st {};
  EXPECT_EQ(::stat(p.c_str(), &st), 0) << p;
  return st.st_mode & 0777;
}

// Restores an environment variable at scope exit.
struct EnvGuard {
  std::string name;
  std::optional<std::string> old;
  explicit EnvGuard(std::string n) : name(std::move(n)) {
    if (const char* v = std::getenv(name.c_str())) old = v;
  }
  ~EnvGuard() {
    if (old)
      ::setenv(name.c_str(), old->c_str(), 1);
    else
      ::unsetenv(name.c_str());
  }
};

TEST_F(CurveKeys, SecretKeyIs0600FromCreationAndFoldersArePrivate) {
  auto kp = proto::generate_curve_keypair();
  ASSERT_TRUE(kp.has_value());
  const mode_t old = ::umask(0);
  auto w = proto::write_curve_keypair(*kp, dir_ / "clients" / "operators" / "alice");
  ::umask(old);
  ASSERT_TRUE(w.has_value()) << w.error().message;
  EXPECT_EQ(mode_of(dir_ / "clients" / "operators" / "alice.key"), 0600u);
  EXPECT_EQ(mode_of(dir_ / "clients" / "operators" / "alice.pub"), 0644u);
  EXPECT_EQ(mode_of(dir_ / "clients" / "operators"), 0700u);
  auto sec = proto::read_curve_secret_key(dir_ / "clients" / "operators" / "alice.key");
  ASSERT_TRUE(sec.has_value()) << sec.error().message;
  EXPECT_EQ(*sec, kp->secret_key);
}

TEST_F(CurveKeys, ExistingPairIsNotOverwrittenWithoutForce) {
  auto a = proto::generate_curve_keypair();
  auto b = proto::generate_curve_keypair();
  ASSERT_TRUE(a && b);
  ASSERT_TRUE(proto::write_curve_keypair(*a, dir_ / "server").has_value());
  auto again = proto::write_curve_keypair(*b, dir_ / "server");
  ASSERT_FALSE(again.has_value());
  EXPECT_NE(again.error().message.find("--force"), std::string::npos) << again.error().message;
  EXPECT_EQ(*proto::read_curve_key(dir_ / "server.key"), a->secret_key);
  EXPECT_EQ(*proto::read_curve_key(dir_ / "server.pub"), a->public_key);
  // Only one of the two files present is refused as well (nothing half-replaced).
  fs::remove(dir_ / "server.pub");
  EXPECT_FALSE(proto::write_curve_keypair(*b, dir_ / "server").has_value());
  EXPECT_FALSE(fs::exists(dir_ / "server.pub"));
  // --force replaces the pair.
  ASSERT_TRUE(proto::write_curve_keypair(*b, dir_ / "server", true).has_value());
  EXPECT_EQ(*proto::read_curve_key(dir_ / "server.key"), b->secret_key);
  EXPECT_EQ(*proto::read_curve_key(dir_ / "server.pub"), b->public_key);
  EXPECT_EQ(mode_of(dir_ / "server.key"), 0600u);
}

TEST_F(CurveKeys, GroupOrWorldReadableSecretKeyIsRefused) {
  auto kp = proto::generate_curve_keypair();
  ASSERT_TRUE(kp.has_value());
  ASSERT_TRUE(proto::write_curve_keypair(*kp, dir_ / "server").has_value());
  for (mode_t m : {0640u, 0604u, 0660u}) {
    ASSERT_EQ(::chmod((dir_ / "server.key").c_str(), m), 0);
    auto r = proto::read_curve_secret_key(dir_ / "server.key");
    ASSERT_FALSE(r.has_value()) << std::oct << m;
    EXPECT_EQ(r.error().code, ErrorCode::kPermission);
    EXPECT_NE(r.error().message.find("chmod 600 " + (dir_ / "server.key").string()),
              std::string::npos)
        << r.error().message;
  }
  ASSERT_EQ(::chmod((dir_ / "server.key").c_str(), 0400), 0);
  EXPECT_TRUE(proto::read_curve_secret_key(dir_ / "server.key").has_value());
}

TEST_F(CurveKeys, DefaultKeysFolderIsNeverTheCurrentFolder) {
  EnvGuard keys("SAI_KEYS_DIR"), home("HOME");
  ::unsetenv("SAI_KEYS_DIR");
  ::unsetenv("HOME");
  auto none = proto::default_keys_dir();
  ASSERT_FALSE(none.has_value());
  EXPECT_NE(none.error().message.find("SAI_KEYS_DIR"), std::string::npos);
  ::setenv("HOME", "/home/op", 1);
  EXPECT_EQ(*proto::default_keys_dir(), fs::path("/home/op/.config/sai/keys"));
  ::setenv("SAI_KEYS_DIR", "/etc/sai/keys", 1);
  EXPECT_EQ(*proto::default_keys_dir(), fs::path("/etc/sai/keys"));
}

}  // namespace
