// sai-skills: train and evaluate Skill-CPD skills (issue 5 §2). The same entry point serves
// `sai-host skills ...`.
#include "host/skill/skills_cli.hpp"

int main(int argc, char** argv) { return sai::host::skill::skills_cli(argc, argv); }
