// Fuzzes the HSMM model loader (load_hsmm, the files `sai-host skills train` writes and
// `sai-host serve --skills` reads). A model it accepts must be usable: building a recogniser from
// it and feeding it samples gives values or Errors, never a crash, hang, leak or UB.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "fuzz_util.hpp"
#include "host/skill/hsmm.hpp"
#include "host/skill/hsmm_io.hpp"
#include "host/skill/recognizer.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auto m = sai::host::skill::load_hsmm(sai::fuzz::write_input(data, size, ".hsmm.yaml"));
  if (!m) return 0;
  SAI_FUZZ_CHECK(m->position_dim > 0);
  std::vector<sai::host::skill::HsmmModel> models{*m};
  sai::host::skill::RecognitionOptions o;
  o.template_sigma = 0.0;  // older files have no templates; recognition must still work
  auto rec = sai::host::skill::SkillRecognizer::create(models, o);
  if (!rec) return 0;
  Eigen::VectorXd p = Eigen::VectorXd::Zero(m->position_dim);
  for (int i = 0; i < 20; ++i) {
    p(0) += 0.1;
    (void)rec->update(p);
  }
  return 0;
}
