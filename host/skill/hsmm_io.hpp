// HSMM model files (docs/skills.md): a YAML text format, `format: sai-hsmm-1`.
//
// Promises:
//  * save_hsmm() validates the model first and writes the file atomically (shared/io/atomic_file):
//    a reader sees the old file or the whole new one. Numbers round-trip exactly (17 significant
//    digits; the recognition templates 10).
//  * load_hsmm() validates every field (sizes, finiteness, positive definiteness, stochastic rows)
//    and reports the file and the field that is wrong; unknown keys are errors.
#pragma once

#include <filesystem>

#include "host/skill/hsmm.hpp"
#include "shared/error.hpp"

namespace sai::host::skill {

Result<void> save_hsmm(const HsmmModel& model, const std::filesystem::path& file);
Result<HsmmModel> load_hsmm(const std::filesystem::path& file);

}  // namespace sai::host::skill
