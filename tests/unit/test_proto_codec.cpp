// sai_proto codec: size cap, parse, version, body, finite checks; endpoints.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "proto/codec.hpp"
#include "proto/curve_keys.hpp"
#include "proto/endpoint.hpp"

namespace {

using namespace sai;

v1::Frame teleop(double x) {
  v1::Frame f;
  auto* t = f.mutable_teleop();
  t->set_arm("arm");
  t->mutable_pose()->mutable_position()->set_x(x);
  t->mutable_pose()->mutable_orientation()->set_w(1.0);
  proto::stamp(f, "test", 1);
  return f;
}

TEST(ProtoCodec, RoundTrip) {
  const auto s = proto::encode(teleop(0.5));
  auto f = proto::decode(s.data(), s.size());
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(f->teleop().arm(), "arm");
  EXPECT_DOUBLE_EQ(f->teleop().pose().position().x(), 0.5);
  EXPECT_EQ(f->header().version(), proto::kProtocolVersion);
  EXPECT_STREQ(proto::body_name(*f), "teleop");
}

TEST(ProtoCodec, RejectsEmptyOversizedTruncatedAndGarbage) {
  EXPECT_EQ(proto::decode("", 0).error().code(), v1::Error::MALFORMED);
  const std::string big(proto::kMaxFrameBytes + 1, 'x');
  EXPECT_EQ(proto::decode(big.data(), big.size()).error().code(), v1::Error::TOO_LARGE);
  auto s = proto::encode(teleop(0.5));
  auto t = proto::decode(s.data(), s.size() - 3);
  EXPECT_FALSE(t.has_value());
  std::mt19937 rng(7);
  for (int i = 0; i < 500; ++i) {
    std::string junk(1 + rng() % 200, '\0');
    for (auto& c : junk) c = static_cast<char>(rng());
    auto r = proto::decode(junk.data(), junk.size());  // never throws or crashes
    if (!r) {
      EXPECT_FALSE(r.error().message().empty());
    }
  }
}

TEST(ProtoCodec, RejectsWrongVersionAndMissingBody) {
  auto f = teleop(0.1);
  f.mutable_header()->set_version(2);
  auto s = proto::encode(f);
  EXPECT_EQ(proto::decode(s.data(), s.size()).error().code(), v1::Error::BAD_VERSION);
  v1::Frame empty;
  proto::stamp(empty, "t", 1);
  s = proto::encode(empty);
  EXPECT_EQ(proto::decode(s.data(), s.size()).error().code(), v1::Error::MALFORMED);
}

TEST(ProtoCodec, RejectsNonFiniteAnywhere) {
  auto s = proto::encode(teleop(std::nan("")));
  auto r = proto::decode(s.data(), s.size());
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code(), v1::Error::NOT_FINITE);
  EXPECT_NE(r.error().message().find("teleop.pose.position.x"), std::string::npos)
      << r.error().message();
  v1::Frame j;
  j.mutable_jog()->add_velocity(0.0);
  j.mutable_jog()->add_velocity(INFINITY);
  proto::stamp(j, "t", 1);
  s = proto::encode(j);
  EXPECT_EQ(proto::decode(s.data(), s.size()).error().code(), v1::Error::NOT_FINITE);
}

TEST(ProtoEndpoint, TcpAndIpc) {
  auto t = proto::rt_endpoints("tcp://127.0.0.1:7600");
  ASSERT_TRUE(t.has_value());
  EXPECT_EQ(t->first, "tcp://127.0.0.1:7600");
  EXPECT_EQ(t->second, "tcp://127.0.0.1:7601");
  auto i = proto::operator_endpoints("ipc:///tmp/x");
  ASSERT_TRUE(i.has_value());
  EXPECT_EQ(i->first, "ipc:///tmp/x.req");
  EXPECT_FALSE(proto::rt_endpoints("udp://1.2.3.4:5").has_value());
  EXPECT_FALSE(proto::rt_endpoints("tcp://127.0.0.1:65535").has_value());
}

TEST(ProtoCurveKeys, GenerateWriteRead) {
  auto kp = proto::generate_curve_keypair();
  ASSERT_TRUE(kp.has_value()) << kp.error().message;
  const auto dir =
      std::filesystem::temp_directory_path() / ("sai_keys_" + std::to_string(::getpid()));
  ASSERT_TRUE(proto::write_curve_keypair(*kp, dir / "c").has_value());
  auto pub = proto::read_curve_key(dir / "c.pub");
  ASSERT_TRUE(pub.has_value());
  EXPECT_EQ(*pub, kp->public_key);
  auto derived = proto::curve_public_of(kp->secret_key);
  ASSERT_TRUE(derived.has_value());
  EXPECT_EQ(*derived, kp->public_key);
  auto keys = proto::read_public_keys(dir);
  ASSERT_TRUE(keys.has_value());
  EXPECT_EQ(keys->size(), 1u);
  std::filesystem::remove_all(dir);
}

}  // namespace
