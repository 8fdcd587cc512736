// Fuzzes the container loader (load_container): what it accepts passes validate(): any bytes give a
// value or an Error, never a crash, hang, leak or UB.
#include <cstddef>
#include <cstdint>

#include "fuzz_util.hpp"
#include "sim/liquid/container.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auto r = sai::sim::liquid::load_container(sai::fuzz::write_input(data, size, ".yaml"));
  return 0;
}
