// sai-host's request validation (GatewayCore::on_request, as the ROUTER socket feeds it) over a
// sequence of requests from a few clients: the input is records [client id byte][length, 2
// bytes][frame bytes]. Every request gets a reply, and nothing forwarded to sai-rt is non-finite.
#include <cstddef>
#include <cstdint>
#include <string>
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
  std::int64_t now = 1'000'000'000;
  std::size_t at = 0;
  while (at + 3 <= size) {
    const std::string id = "client" + std::to_string(data[at] % 4);
    const std::size_t n = std::min<std::size_t>(size - at - 3, data[at + 1] | (data[at + 2] << 8));
    at += 3;
    const sai::v1::Frame reply = core.on_request(id, data + at, n, now, to_rt);
    SAI_FUZZ_CHECK(reply.body_case() != sai::v1::Frame::BODY_NOT_SET);
    at += n;
    now += 3'000'000;
    core.tick(now, to_rt);
    for (const auto& f : to_rt) SAI_FUZZ_CHECK(sai::proto::first_non_finite(f).empty());
    to_rt.clear();
  }
  return 0;
}
