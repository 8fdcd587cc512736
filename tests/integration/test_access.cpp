// Who may command the robot, at sai-host (issue 13 §2): roles come from the key's allowlist
// folder (clients/operators/ vs clients/observers/; the old flat clients/ admits observers only),
// not from what a client says in hello; --insecure serves loopback only; without --keys,
// SAI_KEYS_DIR or HOME there is no keys folder (never the current one); keygen keeps an
// existing pair. Real sai-rt + sai-host processes, ipc:// in a per-test folder.
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "proto/curve_keys.hpp"
#include "support/process.hpp"
#include "tools/client/sai_client.hpp"

namespace {

using namespace sai;
namespace fs = std::filesystem;

const std::string kBin = SAI_BINARY_DIR;
const std::string kRobot = SAI_CONFIG_DIR "/robots/jaco2.yaml";

using test::run_cmd;
using test::slurp;

class Access : public test::ProcessTest {
 protected:
  Access() : ProcessTest("sai_access") {}
  void keygen(const fs::path& prefix) {
    auto kp = proto::generate_curve_keypair();
    ASSERT_TRUE(kp.has_value());
    auto w = proto::write_curve_keypair(*kp, prefix);
    ASSERT_TRUE(w.has_value()) << w.error().message;
  }
  client::ClientOptions opts(const std::string& name, const fs::path& key, v1::Role role) {
    client::ClientOptions o;
    o.endpoint = op_ep_;
    o.server_key_file = (dir_ / "keys" / "server.pub").string();
    o.key_file = key.string();
    o.name = name;
    o.role = role;
    o.timeout_ms = 3000;
    return o;
  }
  // Connects, retrying while sai-host starts; the last error otherwise.
  Result<std::unique_ptr<client::Client>> connect(const client::ClientOptions& o) {
    Result<std::unique_ptr<client::Client>> r = make_error(ErrorCode::kTimeout, "not tried");
    for (int i = 0; i < 10; ++i) {
      r = client::Client::connect(o);
      if (r || r.error().message.find("NOT_PERMITTED") != std::string::npos) return r;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    return r;
  }
};

TEST_F(Access, ObserverKeysCannotOperate) {
  keygen(dir_ / "keys" / "server");
  keygen(dir_ / "keys" / "clients" / "operators" / "alice");
  keygen(dir_ / "keys" / "clients" / "observers" / "bob");
  keygen(dir_ / "keys" / "clients" / "carol");  // the old flat folder
  rt_.start({kBin + "/rt/sai-rt", "--robot", kRobot, "--hal", "sim", "--duration", "120",
             "--planner", "rmrc", "--host-endpoint", rt_ep_},
            dir_ / "rt.log");
  host_.start({kBin + "/host/sai-host", "serve", "--robot", kRobot, "--keys",
               (dir_ / "keys").string(), "--listen", op_ep_, "--rt", rt_ep_},
              dir_ / "host.log");
  const auto ops = dir_ / "keys" / "clients" / "operators";
  const auto obs = dir_ / "keys" / "clients" / "observers";
  auto alice = connect(opts("alice", ops / "alice.key", v1::ROLE_OPERATOR));
  ASSERT_TRUE(alice.has_value()) << alice.error().message;
  // bob's key is an observer's: claiming the operator role is refused.
  auto bob_op = connect(opts("bob", obs / "bob.key", v1::ROLE_OPERATOR));
  ASSERT_FALSE(bob_op.has_value());
  EXPECT_NE(bob_op.error().message.find("NOT_PERMITTED"), std::string::npos)
      << bob_op.error().message;
  // As an observer bob may watch, not take the lease nor reset.
  auto bob = connect(opts("bob", obs / "bob.key", v1::ROLE_OBSERVER));
  ASSERT_TRUE(bob.has_value()) << bob.error().message;
  EXPECT_TRUE((*bob)->status().has_value());
  auto lease = (*bob)->acquire_lease();
  ASSERT_FALSE(lease.has_value());
  EXPECT_NE(lease.error().message.find("NOT_PERMITTED"), std::string::npos)
      << lease.error().message;
  // The flat folder's key is an observer's too.
  auto carol = connect(opts("carol", dir_ / "keys" / "clients" / "carol.key", v1::ROLE_OPERATOR));
  ASSERT_FALSE(carol.has_value());
  EXPECT_NE(carol.error().message.find("NOT_PERMITTED"), std::string::npos)
      << carol.error().message;
  // alice, an operator, may.
  EXPECT_TRUE((*alice)->acquire_lease().has_value());
  EXPECT_TRUE(host_.alive());
  host_.stop();
  const std::string log = slurp(dir_ / "host.log");
  EXPECT_NE(log.find("OBSERVERS only"), std::string::npos) << log;
  EXPECT_NE(log.find("1 operator and 2 observer key(s)"), std::string::npos) << log;
}

TEST_F(Access, InsecureServesLoopbackOnly) {
  int rc = -1;
  const std::string out =
      run_cmd(kBin + "/host/sai-host serve --robot " + kRobot +
                  " --insecure --listen tcp://0.0.0.0:17540 --rt " + rt_ep_ + " --duration 1",
              &rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("loopback"), std::string::npos) << out;
  const std::string lan =
      run_cmd(kBin + "/host/sai-host serve --robot " + kRobot +
                  " --insecure --listen tcp://192.0.2.10:17540 --rt " + rt_ep_ + " --duration 1",
              &rc);
  EXPECT_EQ(rc, 2) << lan;
  // Loopback is fine.
  const std::string lo =
      run_cmd(kBin + "/host/sai-host serve --robot " + kRobot + " --insecure --listen ipc://" +
                  (dir_ / "lo").string() + " --rt " + rt_ep_ + " --duration 0.3",
              &rc);
  EXPECT_EQ(rc, 0) << lo;
}

TEST_F(Access, NoKeysFolderIsNeverTheCurrentFolder) {
  // Keys lying in the current folder, as the old fallback would have read them.
  const fs::path cwd = dir_ / "cwd";
  keygen(cwd / "server");
  keygen(cwd / "clients" / "operators" / "x");
  int rc = -1;
  const std::string out =
      run_cmd("cd " + cwd.string() + " && env -u HOME -u SAI_KEYS_DIR " + kBin +
                  "/host/sai-host serve --robot " + kRobot + " --listen ipc://" +
                  (dir_ / "op").string() + " --rt " + rt_ep_ + " --duration 0.5",
              &rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("neither SAI_KEYS_DIR nor HOME"), std::string::npos) << out;
}

TEST_F(Access, KeygenKeepsAnExistingPairUnlessForced) {
  const std::string saictl = kBin + "/tools/saictl";
  const fs::path prefix = dir_ / "k" / "server";
  int rc = -1;
  std::string out = run_cmd(saictl + " keygen " + prefix.string(), &rc);
  ASSERT_EQ(rc, 0) << out;
  const std::string first = *proto::read_curve_key(prefix.string() + ".key");
  out = run_cmd(saictl + " keygen " + prefix.string(), &rc);
  EXPECT_NE(rc, 0) << out;
  EXPECT_NE(out.find("--force"), std::string::npos) << out;
  EXPECT_EQ(*proto::read_curve_key(prefix.string() + ".key"), first);
  out = run_cmd(saictl + " keygen " + prefix.string() + " --force", &rc);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(*proto::read_curve_key(prefix.string() + ".key"), first);
}

// saictl record checks every write and the JSON conversion (issue 13 §3): a write that fails
// (the file size limit, EFBIG, stands in for a full disk) exits non-zero and leaves no FILE; a
// good run leaves the whole recording.
TEST_F(Access, RecordFailsLoudlyWhenItCannotWrite) {
  rt_.start({kBin + "/rt/sai-rt", "--robot", kRobot, "--hal", "sim", "--duration", "120",
             "--planner", "rmrc", "--host-endpoint", rt_ep_},
            dir_ / "rt.log");
  host_.start({kBin + "/host/sai-host", "serve", "--robot", kRobot, "--insecure", "--listen",
               op_ep_, "--rt", rt_ep_},
              dir_ / "host.log");
  const std::string saictl = kBin + "/tools/saictl --insecure --connect " + op_ep_;
  int rc = -1;
  for (int i = 0; i < 50; ++i) {  // until sai-host answers and relays sai-rt's state
    const std::string st = run_cmd(saictl + " status", &rc);
    if (rc == 0 && st.find("rt link: ok") != std::string::npos) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  ASSERT_EQ(rc, 0);
  const fs::path good = dir_ / "good.jsonl";
  std::string out = run_cmd(saictl + " record " + good.string() + " --duration 1", &rc);
  ASSERT_EQ(rc, 0) << out;
  const std::string text = slurp(good);
  EXPECT_GT(text.size(), 1000u) << out;
  EXPECT_EQ(text.back(), '\n');
  const fs::path bad = dir_ / "bad.jsonl";
  out = run_cmd("bash -c \"trap '' XFSZ; ulimit -f 8; " + saictl + " record " + bad.string() +
                    " --duration 2\"",
                &rc);
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("was not written"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(bad));
  for (const auto& e : fs::directory_iterator(dir_)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
  }
}

}  // namespace
