// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/io/height_model_file.hpp"

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include "undergrowth/io/atomic_file.hpp"

namespace undergrowth::io {

void write_height_model_file(const std::filesystem::path& file, const HeightModelFileData& data) {
  std::ostringstream out;
  out.precision(17);
  const HeightModelParams& p = data.params;
  out << "undergrowth-height-model 1\n"
      << "bin_size " << p.bin_size << "\nmin_offset " << p.min_offset << "\nmax_offset "
      << p.max_offset << "\nfloor_fraction " << p.floor_fraction << "\nprior_strength "
      << p.prior_strength << "\nsample_weight " << data.sample_weight << "\nnum_bins "
      << data.counts.size() << "\ncounts\n";
  for (const double c : data.counts) out << c << '\n';
  write_file_atomically(file, out.str());
}

HeightModelFileData read_height_model_file(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error(file.string() + ": cannot open height model");
  const auto fail = [&](const std::string& what) {
    return std::runtime_error(file.string() + ": " + what);
  };
  std::string magic;
  int version = 0;
  if (!(in >> magic >> version) || magic != "undergrowth-height-model" || version != 1) {
    throw fail("not an undergrowth height model (expected header 'undergrowth-height-model 1')");
  }
  HeightModelFileData data;
  HeightModelParams& p = data.params;
  std::size_t bins = 0;
  const auto read_field = [&](const char* key, auto& value) {
    std::string k;
    if (!(in >> k) || k != key || !(in >> value)) {
      throw fail(std::string("expected field '") + key + "'");
    }
  };
  read_field("bin_size", p.bin_size);
  read_field("min_offset", p.min_offset);
  read_field("max_offset", p.max_offset);
  read_field("floor_fraction", p.floor_fraction);
  read_field("prior_strength", p.prior_strength);
  read_field("sample_weight", data.sample_weight);
  read_field("num_bins", bins);
  try {
    p.validate();
  } catch (const std::invalid_argument& e) {
    throw fail(e.what());
  }
  // The number of bins the range implies, exactly as HeightModel computes it.
  HeightModelParams no_prior = p;
  no_prior.prior_strength = 0.0;
  const std::size_t expected = HeightModel<double>(no_prior).num_bins();
  if (bins != expected) {
    throw fail("num_bins " + std::to_string(bins) + " does not match the range (" +
               std::to_string(expected) + " bins)");
  }
  std::string k;
  if (!(in >> k) || k != "counts") throw fail("expected 'counts'");
  data.counts.resize(bins);
  for (std::size_t b = 0; b < bins; ++b) {
    double c = 0.0;
    if (!(in >> c)) {
      throw fail("truncated: read " + std::to_string(b) + " of " + std::to_string(bins) +
                 " counts");
    }
    if (!std::isfinite(c) || c < 0.0) {
      throw fail("count " + std::to_string(b) + " is negative or not finite");
    }
    data.counts[b] = c;
  }
  std::string extra;
  if (in >> extra) throw fail("unexpected data after the counts");
  if (!std::isfinite(data.sample_weight) || data.sample_weight < 0.0) {
    throw fail("sample_weight is negative or not finite");
  }
  return data;
}

}  // namespace undergrowth::io
