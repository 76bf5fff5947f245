// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/io/height_model_file.hpp"

#include <csignal>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <sys/resource.h>

#include "support/temp_dir.hpp"

using undergrowth::HeightModel;
using undergrowth::HeightModelParams;

namespace {

// One scratch folder per process (ctest runs each test case in its own process).
const undergrowth::testing::TempDir& scratch() {
  static const undergrowth::testing::TempDir dir("undergrowth_height_model_file_test_");
  return dir;
}

std::filesystem::path scratch_file(const std::string& name) {
  return scratch() / name;
}

void write_text(const std::filesystem::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out << text;
}

std::string read_text(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Runs load_height_model() on `text` and returns the exception message ("" when it did not
// throw).
std::string load_error(const std::string& name, const std::string& text) {
  const std::filesystem::path file = scratch_file(name);
  write_text(file, text);
  std::string message;
  try {
    (void)undergrowth::io::load_height_model(file);
  } catch (const std::runtime_error& e) {
    message = e.what();
  }
  std::filesystem::remove(file);
  return message;
}

std::string valid_header(std::size_t bins) {
  return "undergrowth-height-model 1\nbin_size 0.01\nmin_offset -0.5\nmax_offset 1\n"
         "floor_fraction 0.001\nprior_strength 0\nsample_weight 3\nnum_bins " +
         std::to_string(bins) + "\ncounts\n";
}

// 3 bins, counts 0.0375, 0.75, 0 after a decay: what HeightModel::save wrote for it (the format
// must not change: warm starts read files of earlier versions).
HeightModel<double> small_model() {
  HeightModelParams p;
  p.bin_size = 0.5;
  p.min_offset = -0.5;
  p.max_offset = 1.0;
  p.prior_strength = 0.0;
  HeightModel<double> m(p);
  m.add(0.1, 2.5);
  m.add(-0.3, 0.125);
  m.decay(0.3);
  return m;
}

const char* const kSmallModelFile =
    "undergrowth-height-model 1\nbin_size 0.5\nmin_offset -0.5\nmax_offset 1\n"
    "floor_fraction 0.001\nprior_strength 0\nsample_weight 0.78749999999999998\nnum_bins 3\n"
    "counts\n0.037499999999999999\n0.75\n0\n";

}  // namespace

TEST_CASE("Height-model files keep the format byte for byte", "[height_model_file]") {
  const std::filesystem::path file = scratch_file("golden.txt");
  undergrowth::io::save_height_model(file, small_model());
  CHECK(read_text(file) == kSmallModelFile);
}

TEMPLATE_TEST_CASE("Height-model file save and load round-trip",
                   "[height_model_file]",
                   float,
                   double) {
  HeightModelParams p;
  p.bin_size = 0.02;
  p.min_offset = -0.3;
  p.max_offset = 0.9;
  p.floor_fraction = 0.01;
  p.prior_strength = 50.0;
  HeightModel<TestType> m(p);
  m.add(0.05, 3.0);
  m.add(-0.2, 0.125);
  m.decay(0.9);
  const std::filesystem::path file = scratch_file("roundtrip_" + std::to_string(sizeof(TestType)));
  undergrowth::io::save_height_model(file, m);
  const HeightModel<TestType> back = undergrowth::io::load_height_model<TestType>(file);
  std::filesystem::remove(file);
  CHECK(back.num_bins() == m.num_bins());
  CHECK(back.params().bin_size == p.bin_size);
  CHECK(back.params().min_offset == p.min_offset);
  CHECK(back.params().max_offset == p.max_offset);
  CHECK(back.params().floor_fraction == p.floor_fraction);
  CHECK(back.params().prior_strength == p.prior_strength);
  CHECK(back.sample_weight() == m.sample_weight());
  for (std::size_t b = 0; b < m.num_bins(); ++b) {
    CHECK(back.counts()[b] == m.counts()[b]);  // 17 digits: exact for float and double
    CHECK(back.log_table()[b] == m.log_table()[b]);
  }
}

TEST_CASE("Height-model file load of a missing file names the file", "[height_model_file]") {
  const std::filesystem::path file = scratch_file("does_not_exist");
  std::filesystem::remove(file);
  try {
    (void)undergrowth::io::load_height_model(file);
    FAIL("load did not throw");
  } catch (const std::runtime_error& e) {
    CHECK_THAT(e.what(), Catch::Contains(file.string()));
  }
}

TEST_CASE("Height-model file load errors name the file and the problem", "[height_model_file]") {
  std::string counts;
  for (int b = 0; b < 150; ++b) counts += "1\n";
  struct Case {
    std::string name;
    std::string text;
    std::string problem;
  };
  const Case c = GENERATE_COPY(
      Case{"header", "undergrowth-height-model 2\n", "header"},
      Case{"garbage", "hello world\n", "header"},
      Case{"field", "undergrowth-height-model 1\nbin_size 0.01\nmax_offset 1\n", "min_offset"},
      Case{"truncated", valid_header(150) + "1\n2\n3\n", "truncated"},
      Case{"negative", valid_header(150) + "-1\n" + counts.substr(2), "negative"},
      Case{"num_bins", valid_header(149) + counts, "num_bins"},
      Case{"extra", valid_header(150) + counts + "5\n", "unexpected"},
      Case{"params",
           "undergrowth-height-model 1\nbin_size 0\nmin_offset -0.5\nmax_offset 1\n"
           "floor_fraction 0.001\nprior_strength 0\nsample_weight 3\nnum_bins 150\n",
           "bin_size"});
  INFO("case " << c.name);
  const std::string message = load_error(c.name, c.text);
  CHECK_THAT(message, Catch::Contains(scratch_file(c.name).string()));
  CHECK_THAT(message, Catch::Contains(c.problem));
}

TEST_CASE("Height-model file loads a hand-written valid file", "[height_model_file]") {
  std::string counts;
  for (int b = 0; b < 150; ++b) counts += b == 60 ? "3\n" : "1\n";
  CHECK(load_error("valid", valid_header(150) + counts).empty());
  const std::filesystem::path file = scratch_file("valid2");
  write_text(file, valid_header(150) + counts);
  const HeightModel<double> m = undergrowth::io::load_height_model(file);
  std::filesystem::remove(file);
  CHECK(m.sample_weight() == 3.0);
  CHECK(m.total_weight() == Approx(152.0));
  CHECK(m.counts()[60] == 3.0);
}

TEST_CASE("Saving a height model never follows a planted symlink", "[height_model_file]") {
  const std::filesystem::path victim = scratch_file("victim.txt");
  write_text(victim, "precious");
  const std::filesystem::path file = scratch_file("height_model.txt");
  std::filesystem::create_symlink(victim, file.string() + ".tmp");  // HeightModel::save's name
  undergrowth::io::save_height_model(file, small_model());
  CHECK(read_text(victim) == "precious");
  CHECK(read_text(file) == kSmallModelFile);
}

TEST_CASE("A failing height-model save leaves the old file and no temporary file",
          "[height_model_file]") {
  const undergrowth::testing::TempDir dir("undergrowth_height_model_save_");
  const std::filesystem::path file = dir / "height_model.txt";
  write_text(file, "old");
  HeightModelParams p;
  p.bin_size = 0.001;  // 1500 bins: far more than the 200 bytes allowed below
  HeightModel<double> big(p);
  rlimit saved{};
  REQUIRE(::getrlimit(RLIMIT_FSIZE, &saved) == 0);
  const auto previous = std::signal(SIGXFSZ, SIG_IGN);
  rlimit limit = saved;
  limit.rlim_cur = 200;
  REQUIRE(::setrlimit(RLIMIT_FSIZE, &limit) == 0);
  std::string message;
  try {
    undergrowth::io::save_height_model(file, big);
  } catch (const std::runtime_error& e) {
    message = e.what();
  }
  ::setrlimit(RLIMIT_FSIZE, &saved);
  std::signal(SIGXFSZ, previous);
  CHECK_THAT(message, Catch::StartsWith(file.string() + ": "));
  CHECK(read_text(file) == "old");
  std::size_t entries = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir.path())) {
    (void)entry;
    ++entries;
  }
  CHECK(entries == 1);
}
