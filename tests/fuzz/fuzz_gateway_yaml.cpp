// Fuzzes sai-host's gateway configuration loader (load_gateway_config): any bytes give a value or
// an Error, never a crash, hang, leak or UB.
#include <cstddef>
#include <cstdint>

#include "fuzz_util.hpp"
#include "host/gateway/gateway_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auto r = sai::host::load_gateway_config(sai::fuzz::write_input(data, size, ".yaml"));
  return 0;
}
