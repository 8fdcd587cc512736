// `sai-skills` / `sai-host skills`: train and evaluate Skill-CPD skills (issue 5 §2,
// docs/skills.md).
#pragma once

namespace sai::host::skill {

// argv[0] is the program name, argv[1] the sub-command (train | eval | feeding-operator |
// import-record). Returns the exit status.
int skills_cli(int argc, char** argv);

}  // namespace sai::host::skill
