// sai-netem (tools/netem): the impairment decisions (seeded, the configured loss / reorder /
// latency), and the fault campaign's network-impaired operator link: an operator streaming
// teleop samples through sai-netem (delay, jitter, loss, reordering) to a real sai-host and
// sai-rt. Expected: sessions, leases and replies still work through the proxy, the arm reaches
// the streamed target without a fault, and an e-stop through the impaired link latches.
#include <regex>

#include "fault/fault_fixture.hpp"
#include "tools/netem/netem.hpp"

namespace {

using namespace sai;
using test::Sample;

TEST(NetemImpairment, SameSeedSameDecisions) {
  netem::ImpairmentConfig c{20.0, 10.0, 0.1, 0.2};
  netem::Impairment a(c, 7), b(c, 7), other(c, 8);
  int differ = 0;
  for (int i = 0; i < 1000; ++i) {
    const auto x = a.decide();
    const auto y = b.decide();
    const auto z = other.decide();
    ASSERT_EQ(x.drop, y.drop);
    ASSERT_EQ(x.reordered, y.reordered);
    ASSERT_EQ(x.latency_ns, y.latency_ns);
    differ += x.latency_ns != z.latency_ns ? 1 : 0;
  }
  EXPECT_GT(differ, 900);
}

TEST(NetemImpairment, RatesAndLatencyRangeAsConfigured) {
  netem::Impairment imp({30.0, 10.0, 0.05, 0.1}, 3);
  const int n = 20000;
  int drops = 0, reorders = 0;
  std::int64_t lo = INT64_MAX, hi = 0;
  for (int i = 0; i < n; ++i) {
    const auto d = imp.decide();
    drops += d.drop;
    reorders += d.reordered;
    if (!d.drop && !d.reordered) {
      lo = std::min(lo, d.latency_ns);
      hi = std::max(hi, d.latency_ns);
    }
  }
  EXPECT_NEAR(drops / double(n), 0.05, 0.01);
  EXPECT_NEAR(reorders / double(n), 0.095, 0.015);  // reordered among the not dropped
  EXPECT_GE(lo, 20'000'000);
  EXPECT_LE(hi, 40'000'000);
  EXPECT_LT(lo, 21'000'000);
  EXPECT_GT(hi, 39'000'000);
}

TEST(NetemImpairment, BadKnobsAreRefused) {
  EXPECT_FALSE(netem::validate({-1, 0, 0, 0}).has_value());
  EXPECT_FALSE(netem::validate({0, 0, 1.5, 0}).has_value());
  auto r = netem::validate({0, 0, 0, std::nan("")});
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("reorder"), std::string::npos) << r.error().message;
}

TEST(NetemDelayQueue, ReleasesInDueOrderAndOvertakes) {
  netem::DelayQueue<int> q;
  q.push(30, 1);
  q.push(10, 2);
  q.push(10, 3);
  q.push(5, 4);  // a "reordered" message due at once
  EXPECT_FALSE(q.ready(4));
  std::vector<int> out;
  while (q.ready(100)) out.push_back(q.pop());
  EXPECT_EQ(out, (std::vector<int>{4, 2, 3, 1}));
}

class NetemLink : public test::FaultTest {
 protected:
  std::string via_;
  test::Proc netem_;
  void start_netem(const std::vector<std::string>& knobs) {
    via_ = "ipc://" + (dir_ / "netem").string();
    std::vector<std::string> a{
        test::kBin + "/tools/sai-netem", "--listen", via_, "--connect", op_ep_, "--seed", "5"};
    a.insert(a.end(), knobs.begin(), knobs.end());
    netem_.start(a, dir_ / "netem.log");
  }
  // A request through the lossy link: retried until a reply comes.
  Result<v1::Frame> request_retry(client::Client& c, const v1::Frame& f, int tries = 20) {
    Result<v1::Frame> r = make_error(ErrorCode::kTimeout, "no reply");
    for (int i = 0; i < tries; ++i) {
      r = c.request(f);
      if (r) return r;
    }
    return r;
  }
};

TEST(NetemCli, BadOptionsSayWhatWasWrong) {
  int rc = 0;
  auto out = test::run_cmd(test::kBin + "/tools/sai-netem --listen ipc:///tmp/x --loss 150%", &rc);
  EXPECT_EQ(rc, 2);
  EXPECT_NE(out.find("loss"), std::string::npos) << out;
  out = test::run_cmd(test::kBin + "/tools/sai-netem --listen ipc:///tmp/x --wobble 3", &rc);
  EXPECT_EQ(rc, 2);
  EXPECT_NE(out.find("unknown option '--wobble'"), std::string::npos) << out;
  out = test::run_cmd(test::kBin + "/tools/sai-netem --delay 3", &rc);
  EXPECT_EQ(rc, 2);
  EXPECT_NE(out.find("--listen EP is required"), std::string::npos) << out;
}

TEST_F(NetemLink, ImpairedOperatorStillDrivesSafelyAndEstopLatches) {
  start_rt();
  start_host();
  start_netem({"--delay", "20", "--jitter", "15", "--loss", "5%", "--reorder", "5%"});
  auto o = opts("remote", "");
  o.endpoint = "ipc://" + (dir_ / "netem").string();
  o.timeout_ms = 500;
  op_ = connect(o);
  ASSERT_NE(op_, nullptr) << "no session through sai-netem";
  auto ready = watcher_->wait_for(
      0, [](const Sample& s) { return s.state == v1::SAFETY_READY; }, 20);
  ASSERT_TRUE(ready.has_value());
  v1::Frame lease;
  lease.mutable_lease()->set_action(v1::LeaseRequest::ACQUIRE);
  auto lr = request_retry(*op_, lease);
  ASSERT_TRUE(lr.has_value()) << lr.error().message;
  ASSERT_TRUE(lr->has_lease_reply() && lr->lease_reply().held()) << lr->DebugString();
  // The delay is really there: a round trip takes at least 2 x (delay - jitter).
  v1::Frame status;
  status.mutable_status_request();
  const std::int64_t t0 = test::mono_ns();
  auto sr = request_retry(*op_, status);
  ASSERT_TRUE(sr.has_value());
  EXPECT_GE(test::mono_ns() - t0, 10'000'000);
  // Stream a 10 cm line at 100 Hz through the impaired link.
  const auto& p = ready->ee.position();
  const auto& q = ready->ee.orientation();
  const std::size_t i0 = watcher_->size();
  std::uint64_t seq = 0;
  const int n = 150;
  for (int i = 0; i <= n + 100; ++i) {
    const double s = std::min(1.0, static_cast<double>(i) / n);
    v1::Frame f;
    auto* t = f.mutable_teleop();
    t->set_arm("arm");
    *t->mutable_pose() =
        client::make_pose(p.x(), p.y() + 0.1 * s, p.z(), q.w(), q.x(), q.y(), q.z());
    t->set_sample_seq(++seq);
    t->set_sample_stamp_ns(static_cast<std::uint64_t>(test::mono_ns()));
    (void)op_->send_async(f);
    op_->poll_replies(0);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  auto reached = watcher_->wait_for(
      i0,
      [&](const Sample& s) {
        const double dy = s.ee.position().y() - (p.y() + 0.1);
        const double dx = s.ee.position().x() - p.x();
        const double dz = s.ee.position().z() - p.z();
        return std::sqrt(dx * dx + dy * dy + dz * dz) < 0.02;
      },
      10);
  EXPECT_TRUE(reached.has_value()) << "the arm did not reach the streamed target";
  for (const auto& s : watcher_->since(i0)) {
    ASSERT_NE(s.state, v1::SAFETY_FAULT) << "fault under the impaired link: " << s.reason;
  }
  // E-stop through the impaired link: retried until acknowledged, then latched.
  const std::size_t i_e = watcher_->size();
  const std::int64_t t_e = test::mono_ns();
  auto er = request_retry(*op_, estop_frame());
  ASSERT_TRUE(er.has_value()) << er.error().message;
  auto latched = watcher_->wait_for(
      i_e, [](const Sample& s) { return s.estop; }, 10);
  ASSERT_TRUE(latched.has_value()) << "the e-stop through sai-netem did not latch";
  auto stop = wait_stopped(i_e, 10);
  ASSERT_TRUE(stop.has_value());
  report("netem_estop", static_cast<double>(latched->servo_ns - t_e) * 1e-6,
         static_cast<double>(stop->servo_ns - t_e) * 1e-6, false);
  // The proxy really impaired the traffic.
  op_.reset();
  ASSERT_EQ(netem_.stop(SIGTERM), 0);
  const std::string log = test::slurp(dir_ / "netem.log");
  std::printf("%s", log.c_str());
  std::smatch m;
  ASSERT_TRUE(std::regex_search(log, m,
                                std::regex("requests: ([0-9]+) in, ([0-9]+) out, ([0-9]+) "
                                           "dropped, ([0-9]+) reordered")))
      << log;
  EXPECT_GT(std::stoull(m[1]), 100u);
  EXPECT_GT(std::stoull(m[3]), 0u);
  EXPECT_GT(std::stoull(m[4]), 0u);
  ASSERT_TRUE(std::regex_search(log, m,
                                std::regex("telemetry: ([0-9]+) in, ([0-9]+) out, ([0-9]+) "
                                           "dropped")))
      << log;
  EXPECT_GT(std::stoull(m[3]), 0u);
}

}  // namespace
