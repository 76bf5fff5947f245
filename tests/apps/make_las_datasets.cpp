// SPDX-License-Identifier: BSD-3-Clause
// make_las_datasets TINY OUT: writes the LAS datasets of the CLI tests (cli.run_*las*) from the
// dataset folder TINY (data/tiny_stubble): OUT/tiny_las (its clouds as .las, 0.1 mm scale),
// OUT/truncated (the same with frame 2 cut in the middle of its points) and OUT/laz (frame 2
// renamed .laz). Replaces OUT's previous contents.

#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>

#include "support/las_writer.hpp"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: make_las_datasets TINY OUT\n");
    return 2;
  }
  try {
    const fs::path tiny = argv[1];
    const fs::path out = argv[2];
    fs::remove_all(out);
    fs::create_directories(out);
    fs::copy(tiny, out / "tiny_las", fs::copy_options::recursive);
    undergrowth::testing::convert_clouds_to_las(out / "tiny_las", 1e-4);

    fs::copy(out / "tiny_las", out / "truncated", fs::copy_options::recursive);
    const fs::path victim = out / "truncated" / "clouds" / "000002.las";
    std::string bytes;
    {
      std::ifstream in(victim, std::ios::binary);
      bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    if (bytes.size() < 1000) throw std::runtime_error(victim.string() + ": unexpectedly small");
    std::ofstream(victim, std::ios::binary | std::ios::trunc)
        .write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
    if (fs::file_size(victim) != bytes.size() / 2) {
      throw std::runtime_error(victim.string() + ": cannot truncate");
    }

    fs::copy(out / "tiny_las", out / "laz", fs::copy_options::recursive);
    fs::rename(out / "laz" / "clouds" / "000002.las", out / "laz" / "clouds" / "000002.laz");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_las_datasets: %s\n", e.what());
    return 1;
  }
  return 0;
}
