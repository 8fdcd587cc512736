// Skill-CPD configuration (config/skills/skill_cpd.yaml; Table 5.2 defaults). Every field is
// optional; unknown keys and malformed values are errors naming the file and the field.
#pragma once

#include <filesystem>

#include "host/skill/hsmm.hpp"
#include "host/skill/skill_cpd.hpp"
#include "shared/error.hpp"

namespace sai::host::skill {

struct SkillConfig {
  HsmmTrainOptions hsmm;
  double sample_period_s = 0.01;
  SkillCpdParams params;
};

SkillConfig default_skill_config();
Result<SkillConfig> load_skill_config(const std::filesystem::path& file);
// skills/skill_cpd.yaml in the config search path (shared/config/search_path.hpp)
std::filesystem::path default_skill_config_path();

}  // namespace sai::host::skill
