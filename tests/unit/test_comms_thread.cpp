// sai-rt's comms thread on real sockets (loopback): an exception inside it holds every arm and
// is reported (issue 13 §1 "exit paths always stop under control").
#include <unistd.h>

#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "hal/mock/mock_arm.hpp"
#include "rt/comms/comms_thread.hpp"
#include "support/test_arm.hpp"

namespace sai::rt {
namespace {

TEST(CommsThread, AFailureInsideHoldsEveryArm) {
  auto arm = test::make_test_arm(3, true);
  std::int64_t now = 1'000'000'000;
  hal::MockArm hal(3, 10000, [&] { return now; });
  ServoLoop loop(arm, ServoOptions{}, hal);
  loop.post_event(EventType::kEnable);
  loop.step(now += 1'000'000);
  Setpoint sp;
  sp.velocity = {0.3, 0.3, 0.3};
  auto jog = [&] {
    sp.stamp_ns = now;
    ++sp.seq;
    loop.submit_setpoint(sp);
    loop.step(now += 1'000'000);
  };
  for (int i = 0; i < 50; ++i) jog();
  ASSERT_EQ(loop.state(), SafetyState::kEnabled);

  CommsOptions o;
  // sai-rt serves only from a folder no other user may enter (mode 0700).
  const std::string dir = "/tmp/sai-test-comms-" + std::to_string(::getpid());
  ::mkdir(dir.c_str(), 0700);
  o.endpoint = "ipc://" + dir + "/rt";
  o.robot_name = "test";
  CommsThread comms({{&arm, &loop, nullptr}}, nullptr, o);
  auto st = comms.start();
  ASSERT_TRUE(st.has_value()) << st.error().message;
  comms.inject_failure();
  for (int i = 0; i < 1000 && !comms.failed(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(comms.failed());
  comms.join();
  jog();  // the servo's next cycle sees the hold; the jog stream no longer drives
  EXPECT_EQ(loop.state(), SafetyState::kHold);
  EXPECT_EQ(loop.reason(), Reason::kUserHold);
  for (int i = 0; i < 500; ++i) loop.step(now += 1'000'000);
  EXPECT_TRUE(loop.stopped());
}

}  // namespace
}  // namespace sai::rt
