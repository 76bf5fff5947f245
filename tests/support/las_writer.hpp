// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// LAS files written by the tests (test helper): a LasFile (version, point format, record length,
/// VLR bytes, scale, offset, points) serialised as the ASPRS LAS 1.2-1.4 layout, little-endian,
/// and a dataset folder's clouds converted to .las. Only X Y Z carry data; every other field of a
/// record is a byte pattern a reader must skip.

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "undergrowth/io/point_file.hpp"

namespace undergrowth::testing {

/// Byte offsets of the public header block's fields (ASPRS LAS 1.4).
namespace las_field {
constexpr std::size_t kVersionMajor = 24, kVersionMinor = 25, kHeaderSize = 94,
                      kOffsetToPoints = 96, kFormat = 104, kRecordLength = 105, kLegacyCount = 107,
                      kScale = 131, kOffset = 155, kMax = 179, kMin = 187, kWaveform = 227,
                      kEvlr = 235, kCount64 = 247;
/// Minimum record length of point data formats 0-10 [bytes].
constexpr std::array<std::size_t, 11> kRecordBytes = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};
}  // namespace las_field

/// A LAS file to write: the int32 records are the points quantised to `scale` around `offset`
/// (or, when `records` is non-empty, those records as given and `points` ignored).
struct LasFile {
  using Record = std::array<std::int32_t, 3>;

  unsigned minor = 2;
  unsigned format = 0;
  std::size_t record_length = 0;  ///< 0: the format's minimum
  std::size_t vlr_bytes = 0;      ///< opaque bytes between the header and the points
  bool legacy_count = true;       ///< LAS 1.4: also write the 32-bit count (else 0)
  Eigen::Vector3d scale = Eigen::Vector3d::Constant(0.001);
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> points;
  std::vector<Record> records;  ///< Written as is when non-empty (e.g. the same at a new offset).

  [[nodiscard]] std::size_t header_bytes() const {
    return minor <= 2 ? 227 : minor == 3 ? 235 : 375;
  }
  [[nodiscard]] std::size_t stride() const {
    return record_length != 0 ? record_length : las_field::kRecordBytes[format];
  }
  [[nodiscard]] Record raw(const Eigen::Vector3d& p) const {
    Record r{};
    for (int k = 0; k < 3; ++k) {
      r[k] = static_cast<std::int32_t>(std::llround((p[k] - offset[k]) / scale[k]));
    }
    return r;
  }
  /// The records the file holds, in order.
  [[nodiscard]] std::vector<Record> all_records() const {
    if (!records.empty()) return records;
    std::vector<Record> out;
    out.reserve(points.size());
    for (const Eigen::Vector3d& p : points) out.push_back(raw(p));
    return out;
  }
  /// The double value a record stands for: offset + scale * raw.
  [[nodiscard]] Eigen::Vector3d value_of(const Record& r) const {
    Eigen::Vector3d s;
    for (int k = 0; k < 3; ++k) s[k] = offset[k] + scale[k] * static_cast<double>(r[k]);
    return s;
  }
  /// The double value the record of point `p` stands for.
  [[nodiscard]] Eigen::Vector3d stored(const Eigen::Vector3d& p) const { return value_of(raw(p)); }
  [[nodiscard]] Eigen::Vector3d min_bound() const {
    Eigen::Vector3d m = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    for (const Record& r : all_records()) m = m.cwiseMin(value_of(r));
    return m;
  }
  [[nodiscard]] Eigen::Vector3d max_bound() const {
    Eigen::Vector3d m = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
    for (const Record& r : all_records()) m = m.cwiseMax(value_of(r));
    return m;
  }

  [[nodiscard]] std::string bytes() const {
    using namespace las_field;
    const std::vector<Record> recs = all_records();
    const std::size_t header = header_bytes();
    std::string out(header + vlr_bytes, '\0');
    std::memcpy(out.data(), "LASF", 4);
    out[kVersionMajor] = 1;
    out[kVersionMinor] = static_cast<char>(minor);
    std::memcpy(&out[26], "undergrowth test", 16);
    put<std::uint16_t>(out, kHeaderSize, static_cast<std::uint16_t>(header));
    put<std::uint32_t>(out, kOffsetToPoints, static_cast<std::uint32_t>(header + vlr_bytes));
    out[kFormat] = static_cast<char>(format);
    put<std::uint16_t>(out, kRecordLength, static_cast<std::uint16_t>(stride()));
    const auto n = static_cast<std::uint32_t>(recs.size());
    put<std::uint32_t>(out, kLegacyCount, minor < 4 || legacy_count ? n : 0U);
    if (minor >= 4) put<std::uint64_t>(out, kCount64, recs.size());
    const Eigen::Vector3d lo = min_bound(), hi = max_bound();
    for (int k = 0; k < 3; ++k) {
      put<double>(out, kScale + 8 * k, scale[k]);
      put<double>(out, kOffset + 8 * k, offset[k]);
      put<double>(out, kMax + 16 * k, recs.empty() ? 0.0 : hi[k]);
      put<double>(out, kMin + 16 * k, recs.empty() ? 0.0 : lo[k]);
    }
    for (std::size_t i = 0; i < vlr_bytes; ++i) out[header + i] = static_cast<char>(0x5A);
    for (std::size_t i = 0; i < recs.size(); ++i) {
      // The other fields (intensity, returns, GPS time, colour, ...) and extra bytes: a pattern
      // the reader must skip.
      std::string record(stride(), static_cast<char>(0xA0 + (i % 16)));
      std::memcpy(record.data(), recs[i].data(), 12);
      out += record;
    }
    return out;
  }

  /// Writes bytes() to `file` (the host must be little-endian, as LAS is).
  /// @throws std::runtime_error naming `file` when it cannot be written.
  void write(const std::filesystem::path& file) const {
    const std::string b = bytes();
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(b.data(), static_cast<std::streamsize>(b.size()));
    if (!out.good()) throw std::runtime_error(file.string() + ": cannot write");
  }

 private:
  template <typename T>
  static void put(std::string& bytes, std::size_t at, T value) {
    std::memcpy(&bytes[at], &value, sizeof(T));
  }
};

/// Replaces every .ply file in `dir`/clouds by a .las of the same name (format 0, LAS 1.2) whose
/// records are its points quantised to `scale` [m] around a zero offset; the frames keep their
/// order (the names sort the same).
inline void convert_clouds_to_las(const std::filesystem::path& dir, double scale) {
  std::vector<std::filesystem::path> plys;
  for (const auto& entry : std::filesystem::directory_iterator(dir / "clouds")) {
    if (entry.path().extension() == ".ply") plys.push_back(entry.path());
  }
  if (plys.empty()) throw std::runtime_error((dir / "clouds").string() + ": no .ply file");
  for (const std::filesystem::path& ply : plys) {
    const io::PointCloudData cloud = io::read_points(ply);
    LasFile las;
    las.scale = Eigen::Vector3d::Constant(scale);
    las.points.reserve(cloud.points.size());
    for (const Eigen::Vector3f& p : cloud.points)
      las.points.push_back(cloud.origin + p.cast<double>());
    std::filesystem::path out = ply;
    las.write(out.replace_extension(".las"));
    std::filesystem::remove(ply);
  }
}

}  // namespace undergrowth::testing
