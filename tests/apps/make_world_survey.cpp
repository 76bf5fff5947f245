// SPDX-License-Identifier: BSD-3-Clause
// make_world_survey OUT: writes the world-frame survey datasets of the CLI tests (cli.run_world_*):
// OUT/one (the survey in one .xyz file) and OUT/two (split into two), each with the plane as
// ground_truth.tif (tests/support/world_survey.hpp). Replaces OUT's previous contents.

#include <cstdio>
#include <exception>
#include <filesystem>

#include "support/world_survey.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_world_survey OUT\n");
    return 2;
  }
  try {
    const std::filesystem::path out = argv[1];
    std::filesystem::remove_all(out);
    const undergrowth::testing::WorldSurvey survey;
    survey.write(out / "one", 1);
    survey.write(out / "two", 2);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_world_survey: %s\n", e.what());
    return 1;
  }
  return 0;
}
