// sai-host's request validation (GatewayCore::on_request, as the ROUTER socket feeds it) over a
// sequence of requests from a few clients: the input is records [client id byte][length, 2
// bytes][frame bytes]. Every request gets a reply: at once, or for an e-stop (deferred until
// sai-rt confirms the latch) exactly one later from drain_replies, by the ack timeout at the
// latest. Nothing forwarded to sai-rt is non-finite.
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <google/protobuf/stubs/logging.h>

#include "fuzz_util.hpp"
#include "host/gateway/gateway_config.hpp"
#include "host/gateway/gateway_core.hpp"
#include "proto/codec.hpp"
#include "shared/robot/robot_model.hpp"

namespace {

struct Fixture {
  sai::robot::RobotModel robot;
  sai::host::GatewayConfig config;
};

const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture x;
    auto r = sai::robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml");
    auto c = sai::host::load_gateway_config(SAI_CONFIG_DIR "/host/gateway.yaml");
    if (!r || !c) std::abort();
    x.robot = *r;
    x.config = *c;
    return x;
  }();
  return f;
}

}  // namespace

// protobuf logs every string field with invalid UTF-8 it parses (to stderr); quiet here.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  google::protobuf::SetLogHandler(nullptr);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const Fixture& fx = fixture();
  sai::host::GatewayCore core(fx.config, fx.robot);
  std::vector<sai::v1::Frame> to_rt;
  std::vector<std::pair<std::string, sai::v1::Frame>> late;
  std::size_t deferred = 0, drained = 0;
  auto drain = [&] {
    core.drain_replies(late);
    for (const auto& [who, r] : late) SAI_FUZZ_CHECK(r.body_case() != sai::v1::Frame::BODY_NOT_SET);
    drained += late.size();
    late.clear();
  };
  std::int64_t now = 1'000'000'000;
  std::size_t at = 0;
  while (at + 3 <= size) {
    const std::string id = "client" + std::to_string(data[at] % 4);
    const std::size_t n = std::min<std::size_t>(size - at - 3, data[at + 1] | (data[at + 2] << 8));
    at += 3;
    const std::size_t pending = core.pending_estops();
    const sai::v1::Frame reply = core.on_request(id, data + at, n, now, to_rt);
    if (reply.body_case() == sai::v1::Frame::BODY_NOT_SET) {
      SAI_FUZZ_CHECK(core.pending_estops() == pending + 1);  // only an e-stop's reply waits
      ++deferred;
    }
    at += n;
    now += 3'000'000;
    core.tick(now, to_rt);
    drain();
    for (const auto& f : to_rt) SAI_FUZZ_CHECK(sai::proto::first_non_finite(f).empty());
    to_rt.clear();
  }
  // No sai-rt here: past the ack timeout every deferred e-stop has had its (error) reply.
  now += static_cast<std::int64_t>(fx.config.estop_ack_timeout_ms * 1e6) + 1'000'000;
  core.tick(now, to_rt);
  drain();
  SAI_FUZZ_CHECK(drained == deferred);
  SAI_FUZZ_CHECK(core.pending_estops() == 0);
  return 0;
}
