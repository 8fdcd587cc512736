// The sai-rt command link's policy pieces (issue 13 §2): which endpoints count as loopback, the
// private ipc:// folder (created 0700; refused when others may enter it), the default endpoint,
// and the field checks that sai-host and sai-rt both run (proto/command_checks.hpp).
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>

#include <gtest/gtest.h>

#include "proto/command_checks.hpp"
#include "proto/endpoint.hpp"
#include "support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using namespace sai;

TEST(RtLinkPolicy, LoopbackEndpoints) {
  for (const char* ep :
       {"ipc:///tmp/x/rt", "inproc://a", "tcp://127.0.0.1:7600", "tcp://127.1.2.3:7600",
        "tcp://localhost:7600", "tcp://[::1]:7600", "tcp://lo:7600"}) {
    EXPECT_TRUE(proto::is_loopback(ep)) << ep;
  }
  for (const char* ep :
       {"tcp://0.0.0.0:7600", "tcp://*:7600", "tcp://192.168.1.2:7600", "tcp://eth0:7600",
        "tcp://robot.local:7600", "tcp://128.0.0.1:7600", "tcp://127.0.0.1.evil:7600",
        "tcp://[::]:7600", "udp://127.0.0.1:1", "tcp://127.0.0.1"}) {
    EXPECT_FALSE(proto::is_loopback(ep)) << ep;
  }
}

TEST(RtLinkPolicy, DefaultEndpointIsIpcInTheUsersRunFolder) {
  const char* old = std::getenv("XDG_RUNTIME_DIR");
  const std::optional<std::string> saved = old ? std::optional<std::string>(old) : std::nullopt;
  ::setenv("XDG_RUNTIME_DIR", "/run/user/1000", 1);
  EXPECT_EQ(proto::default_rt_endpoint(), "ipc:///run/user/1000/sai/rt");
  ::unsetenv("XDG_RUNTIME_DIR");
  EXPECT_EQ(proto::default_rt_endpoint(), "ipc:///tmp/sai-" + std::to_string(::geteuid()) + "/rt");
  if (saved) ::setenv("XDG_RUNTIME_DIR", saved->c_str(), 1);
}

class PrivateIpcDir : public test::TempDirTest {
 protected:
  PrivateIpcDir() : TempDirTest("ipcdir") {}
};

TEST_F(PrivateIpcDir, MissingFoldersAreCreatedPrivate) {
  const std::string ep = "ipc://" + (dir_ / "run" / "sai" / "rt").string();
  auto r = proto::ensure_private_ipc_dir(ep);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  struct stat st {};
  ASSERT_EQ(::stat((dir_ / "run" / "sai").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0700u);
  EXPECT_TRUE(proto::ensure_private_ipc_dir(ep).has_value());  // again: fine
}

TEST_F(PrivateIpcDir, FolderOthersMayEnterIsRefused) {
  fs::create_directories(dir_);
  ASSERT_EQ(::chmod(dir_.c_str(), 0755), 0);
  auto r = proto::ensure_private_ipc_dir("ipc://" + (dir_ / "rt").string());
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("chmod 700 " + dir_.string()), std::string::npos)
      << r.error().message;
  ASSERT_EQ(::chmod(dir_.c_str(), 0700), 0);
  EXPECT_TRUE(proto::ensure_private_ipc_dir("ipc://" + (dir_ / "rt").string()).has_value());
  // A symlink to a folder is refused too (the target could be swapped).
  fs::create_directory_symlink(dir_, dir_.string() + "_link");
  auto l = proto::ensure_private_ipc_dir("ipc://" + dir_.string() + "_link/rt");
  fs::remove(dir_.string() + "_link");
  EXPECT_FALSE(l.has_value());
  // tcp:// needs no folder.
  EXPECT_TRUE(proto::ensure_private_ipc_dir("tcp://127.0.0.1:7600").has_value());
}

v1::Pose pose(double x, double y, double z, double w = 1, double qx = 0) {
  v1::Pose p;
  p.mutable_position()->set_x(x);
  p.mutable_position()->set_y(y);
  p.mutable_position()->set_z(z);
  p.mutable_orientation()->set_w(w);
  p.mutable_orientation()->set_x(qx);
  return p;
}

TEST(CommandChecks, PosesOrientationAndWorkspace) {
  const proto::Box3 box{{-1, -1, 0}, {1, 1, 1}};
  EXPECT_FALSE(proto::check_orientation(pose(0, 0, 0.5), "goal.pose"));
  EXPECT_FALSE(proto::check_position(pose(0, 0, 0.5), "goal.pose", box, "test"));
  const auto far = proto::check_position(pose(5, 0, 0.5), "goal.pose", box, "robot jaco2");
  ASSERT_TRUE(far);
  EXPECT_EQ(far->code(), v1::Error::OUT_OF_RANGE);
  EXPECT_NE(far->message().find("(5.000, 0.000, 0.500)"), std::string::npos) << far->message();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(proto::check_position(pose(nan, 0, 0.5), "goal.pose", box, "t"));
  EXPECT_TRUE(proto::check_orientation(pose(0, 0, 0.5, 0.5), "goal.pose"));  // norm 0.5
  EXPECT_TRUE(proto::check_orientation(pose(0, 0, 0.5, nan), "goal.pose"));
  v1::Pose no_q;
  no_q.mutable_position()->set_z(0.5);
  EXPECT_TRUE(proto::check_orientation(no_q, "goal.pose"));
}

TEST(CommandChecks, JogSizeAndLimits) {
  const std::vector<double> vmax{1.0, 0.5};
  v1::JointJog j;
  j.set_arm("arm");
  j.add_velocity(0.9);
  j.add_velocity(-0.5);
  EXPECT_FALSE(proto::check_jog(j, vmax));
  j.set_velocity(1, -0.51);
  ASSERT_TRUE(proto::check_jog(j, vmax));
  EXPECT_NE(proto::check_jog(j, vmax)->message().find("jog.velocity[1]"), std::string::npos);
  j.set_velocity(1, std::numeric_limits<double>::quiet_NaN());
  EXPECT_TRUE(proto::check_jog(j, vmax));
  j.add_velocity(0.0);
  EXPECT_TRUE(proto::check_jog(j, vmax));  // 3 values for 2 joints
}

// GoalPose grasp fields (issue 20 §3): optional, so a plain goal passes; bounded otherwise.
TEST(CommandChecks, GoalGraspFields) {
  v1::GoalPose g;
  g.set_arm("arm");
  EXPECT_FALSE(proto::check_goal_grasp(g));
  g.add_allowed_contacts(3);
  g.set_approach_m(0.1);
  EXPECT_FALSE(proto::check_goal_grasp(g));
  g.set_approach_m(0.6);
  ASSERT_TRUE(proto::check_goal_grasp(g));
  EXPECT_NE(proto::check_goal_grasp(g)->message().find("goal.approach_m"), std::string::npos);
  g.set_approach_m(-0.01);
  EXPECT_TRUE(proto::check_goal_grasp(g));
  g.set_approach_m(std::numeric_limits<double>::quiet_NaN());
  EXPECT_TRUE(proto::check_goal_grasp(g));
  g.set_approach_m(0.0);
  g.add_allowed_contacts(0);
  ASSERT_TRUE(proto::check_goal_grasp(g));
  EXPECT_NE(proto::check_goal_grasp(g)->message().find("allowed_contacts[1]"), std::string::npos);
  g.clear_allowed_contacts();
  for (int i = 1; i <= proto::kMaxGoalContacts + 1; ++i) g.add_allowed_contacts(i);
  EXPECT_TRUE(proto::check_goal_grasp(g));
}

TEST(CommandChecks, ObstaclesFailClosed) {
  v1::ObstacleSet s;
  auto* o = s.add_obstacles();
  o->set_shape(v1::Obstacle::BOX);
  *o->mutable_pose() = pose(0.5, 0, 0.3);
  o->mutable_size()->set_x(0.1);
  o->mutable_size()->set_y(0.1);
  o->mutable_size()->set_z(0.1);
  EXPECT_FALSE(proto::check_obstacles(s));
  o->set_shape(static_cast<v1::Obstacle::Shape>(7));  // from a newer or broken client
  ASSERT_TRUE(proto::check_obstacles(s));
  EXPECT_NE(proto::check_obstacles(s)->message().find("shape = 7"), std::string::npos);
  o->set_shape(v1::Obstacle::SPHERE);
  o->mutable_size()->set_x(11);
  EXPECT_TRUE(proto::check_obstacles(s));
  o->mutable_size()->set_x(-0.1);
  EXPECT_TRUE(proto::check_obstacles(s));
  o->mutable_size()->set_x(std::numeric_limits<double>::quiet_NaN());
  EXPECT_TRUE(proto::check_obstacles(s));
  o->mutable_size()->set_x(0.1);
  *o->mutable_pose() = pose(0.5, 0, 0.3, 0.2);  // orientation norm 0.2
  EXPECT_TRUE(proto::check_obstacles(s));
  *o->mutable_pose() = pose(500, 0, 0.3);
  EXPECT_TRUE(proto::check_obstacles(s));
  *o->mutable_pose() = pose(0.5, 0, 0.3);
  o->mutable_velocity()->set_y(50);
  EXPECT_TRUE(proto::check_obstacles(s));
  o->mutable_velocity()->set_y(0.2);
  EXPECT_FALSE(proto::check_obstacles(s));
  for (int i = 0; i < proto::kMaxObstaclesPerSet; ++i) *s.add_obstacles() = *o;
  EXPECT_TRUE(proto::check_obstacles(s));  // 33
}

TEST(CommandChecks, Modes) {
  EXPECT_FALSE(proto::check_mode(v1::MODE_DIRECT));
  EXPECT_FALSE(proto::check_mode(v1::MODE_SHARED));
  EXPECT_TRUE(proto::check_mode(v1::MODE_UNSPECIFIED));
  EXPECT_TRUE(proto::check_mode(static_cast<v1::Mode>(42)));
}

}  // namespace
