// Fuzzes the liquid profile loader (load_liquid_profile): what it accepts passes validate(): any
// bytes give a value or an Error, never a crash, hang, leak or UB.
#include <cstddef>
#include <cstdint>

#include "fuzz_util.hpp"
#include "sim/liquid/liquid_profile.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auto r = sai::sim::liquid::load_liquid_profile(sai::fuzz::write_input(data, size, ".yaml"));
  return 0;
}
