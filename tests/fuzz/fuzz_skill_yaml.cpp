// Fuzzes the Skill-CPD configuration loader (load_skill_config): any bytes give a value or an
// Error, never a crash, hang, leak or UB.
#include <cstddef>
#include <cstdint>

#include "fuzz_util.hpp"
#include "host/skill/skill_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auto r = sai::host::skill::load_skill_config(sai::fuzz::write_input(data, size, ".yaml"));
  return 0;
}
