// SPDX-License-Identifier: BSD-3-Clause
// LAS 1.0-1.4 reader: point data record formats 0-10, X Y Z only (int32 scaled by the header's
// scale and offset, in double, returned relative to a whole-metre origin). LAZ is rejected.

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <sstream>
#include <string>

#include "io_support.hpp"
#include "undergrowth/io/point_file.hpp"

namespace undergrowth::io {

namespace {

using internal::fail;

// Public header block sizes [bytes] (ASPRS LAS 1.0-1.4).
constexpr std::size_t kHeaderBytes12 = 227;  // 1.0, 1.1, 1.2
constexpr std::size_t kHeaderBytes13 = 235;  // 1.3: + start of waveform data
constexpr std::size_t kHeaderBytes14 = 375;  // 1.4: + EVLRs, 64-bit counts
// Minimum point data record length of formats 0..10 [bytes].
constexpr std::array<std::size_t, 11> kRecordBytes = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};
// Points farther than this from the origin are beyond what float keeps to a metre [m].
constexpr double kMaxDistanceFromOrigin = 1e7;

std::string compressed_message() {
  return "compressed LAS (LAZ) is not supported; decompress it first "
         "(e.g. `laszip -i in.laz -o out.las`)";
}

std::string number(double v) {
  std::ostringstream s;
  s.precision(15);
  s << v;
  return s.str();
}

struct LasHeader {
  unsigned major = 0, minor = 0;
  std::uint64_t header_size = 0;
  std::uint64_t offset_to_points = 0;
  unsigned format = 0;
  std::uint64_t record_length = 0;
  std::uint64_t count = 0;
  double scale[3] = {0, 0, 0};
  double offset[3] = {0, 0, 0};
  double min[3] = {0, 0, 0};
  double max[3] = {0, 0, 0};
  // Where waveform data / EVLRs start (0: none, or before LAS 1.3 / 1.4).
  std::uint64_t start_of_waveform = 0;
  std::uint64_t start_of_evlrs = 0;
};

// Parses and validates the public header block; `size` is the file's size.
LasHeader parse_header(const std::filesystem::path& file, const char* raw, std::uint64_t size) {
  const bool swap = !internal::host_is_little_endian();
  const auto u8 = [&](std::size_t at) {
    return static_cast<unsigned char>(raw[at]);
  };
  const auto u16 = [&](std::size_t at) {
    return internal::load_little_endian<std::uint16_t>(raw + at, swap);
  };
  const auto u32 = [&](std::size_t at) {
    return internal::load_little_endian<std::uint32_t>(raw + at, swap);
  };
  const auto u64 = [&](std::size_t at) {
    return internal::load_little_endian<std::uint64_t>(raw + at, swap);
  };
  const auto f64 = [&](std::size_t at) {
    return internal::load_little_endian<double>(raw + at, swap);
  };
  const std::string file_bytes = "the file is " + std::to_string(size) + " bytes, ";
  if (size < 4 || std::memcmp(raw, "LASF", 4) != 0) {
    if (size < 4) fail(file, file_bytes + "shorter than a LAS header (227 bytes at least)");
    fail(file, "bad signature " + internal::quote_token(std::string(raw, 4)) +
                   " (expected 'LASF'; not a LAS file)");
  }
  if (size < 26) fail(file, file_bytes + "shorter than a LAS header (227 bytes at least)");
  LasHeader h;
  h.major = u8(24);
  h.minor = u8(25);
  const std::string version = std::to_string(h.major) + "." + std::to_string(h.minor);
  if (h.major != 1 || h.minor > 4) {
    fail(file, "unsupported LAS version " + version + " (expected 1.0 to 1.4)");
  }
  const std::size_t min_header = h.minor <= 2   ? kHeaderBytes12
                                 : h.minor == 3 ? kHeaderBytes13
                                                : kHeaderBytes14;
  if (size < min_header) {
    fail(file, file_bytes + "shorter than the LAS " + version + " header (" +
                   std::to_string(min_header) + " bytes)");
  }
  h.header_size = u16(94);
  h.offset_to_points = u32(96);
  const unsigned format_id = u8(104);
  h.record_length = u16(105);
  if (h.header_size < min_header) {
    fail(file, "header size " + std::to_string(h.header_size) + " is smaller than the LAS " +
                   version + " header (" + std::to_string(min_header) + " bytes)");
  }
  if (h.offset_to_points < h.header_size) {
    fail(file, "offset to point data " + std::to_string(h.offset_to_points) +
                   " is inside the header (header size " + std::to_string(h.header_size) + ")");
  }
  if (h.offset_to_points > size) {
    fail(file, "offset to point data " + std::to_string(h.offset_to_points) +
                   " is beyond the end of the file (" + std::to_string(size) + " bytes)");
  }
  // LASzip marks compressed point data with bit 7 (and bit 6) of the format id.
  if ((format_id & 0xC0U) != 0) fail(file, compressed_message());
  h.format = format_id;
  if (h.format >= kRecordBytes.size()) {
    fail(file, "unknown point data format " + std::to_string(h.format) + " (expected 0 to 10)");
  }
  if (h.format >= 6 && h.minor < 4) {
    fail(file, "point data format " + std::to_string(h.format) + " needs LAS 1.4 (the file is " +
                   version + ")");
  }
  if (h.record_length < kRecordBytes[h.format]) {
    fail(file, "point data record length " + std::to_string(h.record_length) +
                   " is smaller than format " + std::to_string(h.format) + "'s " +
                   std::to_string(kRecordBytes[h.format]) + " bytes");
  }
  const std::uint64_t legacy_count = u32(107);
  h.count = legacy_count;
  if (h.minor >= 4) {
    const std::uint64_t count64 = u64(247);
    if (legacy_count == 0) {
      h.count = count64;
    } else if (count64 != 0 && count64 != legacy_count) {
      fail(file, "the legacy point count " + std::to_string(legacy_count) +
                     " differs from the 64-bit point count " + std::to_string(count64));
    }
  }
  if (h.minor >= 3) h.start_of_waveform = u64(227);
  if (h.minor >= 4) h.start_of_evlrs = u64(235);
  constexpr const char* kAxes[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    h.scale[k] = f64(131 + 8 * k);
    h.offset[k] = f64(155 + 8 * k);
    h.max[k] = f64(179 + 16 * k);
    h.min[k] = f64(187 + 16 * k);
    if (!std::isfinite(h.scale[k]) || h.scale[k] == 0.0) {
      fail(file, std::string(kAxes[k]) + " scale " + number(h.scale[k]) + " is zero or not finite");
    }
    if (!std::isfinite(h.offset[k])) {
      fail(file, std::string(kAxes[k]) + " offset " + number(h.offset[k]) + " is not finite");
    }
  }
  return h;
}

// Stored coordinate `axis` of a record, in double.
double stored(const LasHeader& h, const char* record, int axis, bool swap) {
  const auto raw = internal::load_little_endian<std::int32_t>(record + 4 * axis, swap);
  return h.offset[axis] + h.scale[axis] * static_cast<double>(raw);
}

// The origin: the header's min bounds rounded down to whole metres when they are finite, ordered
// and hold the first finite point of `records` (n records of `stride` bytes); else that point
// rounded down; zero without one.
Eigen::Vector3d choose_origin(
    const LasHeader& h, const char* records, std::size_t n, std::size_t stride, bool swap) {
  Eigen::Vector3d first = Eigen::Vector3d::Zero();
  bool have_first = false;
  for (std::size_t i = 0; i < n && !have_first; ++i, records += stride) {
    for (int k = 0; k < 3; ++k) first[k] = stored(h, records, k, swap);
    have_first = first.allFinite();
  }
  bool bounds_ok = true;
  for (int k = 0; k < 3; ++k) {
    // Bounds are rounded to the scale: allow a few scale steps (and a millimetre) of slack.
    const double slack = 4.0 * std::abs(h.scale[k]) + 1e-3;
    bounds_ok = bounds_ok && std::isfinite(h.min[k]) && std::isfinite(h.max[k]) &&
                h.min[k] <= h.max[k] && std::abs(h.min[k]) < 1e15 &&
                (!have_first || (first[k] >= h.min[k] - slack && first[k] <= h.max[k] + slack));
  }
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  if (bounds_ok) {
    for (int k = 0; k < 3; ++k) origin[k] = std::floor(h.min[k]);
  } else if (have_first) {
    for (int k = 0; k < 3; ++k) origin[k] = std::floor(first[k]);
  }
  return origin.allFinite() ? origin : Eigen::Vector3d::Zero();
}

}  // namespace

PointCloudData read_las(const std::filesystem::path& file) {
  if (internal::lower_extension(file) == ".laz") fail(file, compressed_message());
  internal::FileReader reader(file);
  const std::uint64_t size = reader.size();
  char raw[kHeaderBytes14] = {};
  {
    std::size_t available = 0;
    const char* bytes = reader.peek(kHeaderBytes14, available);
    std::memcpy(raw, bytes, available);
  }
  const LasHeader h = parse_header(file, raw, size);

  // The declared points must fit in the bytes after the point data offset (checked before any
  // allocation).
  const std::uint64_t after_offset = size - h.offset_to_points;
  if (h.count > after_offset / h.record_length) {
    fail(file, "header says " + std::to_string(h.count) + " points of " +
                   std::to_string(h.record_length) + " bytes but only " +
                   std::to_string(after_offset) + " bytes follow the point data offset " +
                   std::to_string(h.offset_to_points) + " (truncated payload)");
  }
  const std::uint64_t points_end = h.offset_to_points + h.count * h.record_length;
  // Waveform data (1.3+) or EVLRs (1.4) may follow the points: from the first of them that lies
  // past the points on, bytes are allowed; anything else after the points is left over.
  std::uint64_t allowed_from = size;
  for (const std::uint64_t start : {h.start_of_waveform, h.start_of_evlrs}) {
    if (start >= points_end && start < allowed_from) allowed_from = start;
  }
  if (allowed_from > points_end) {
    fail(file, "header says " + std::to_string(h.count) + " points but " +
                   std::to_string(allowed_from - points_end) +
                   " bytes are left over after them (the point count is too small; refusing "
                   "to read part of the file)");
  }

  const bool swap = !internal::host_is_little_endian();
  PointCloudData cloud;
  reader.skip(h.offset_to_points - reader.position());
  const auto stride = static_cast<std::size_t>(h.record_length);
  const std::size_t block = std::max<std::size_t>(stride, std::size_t{1} << 20);
  bool origin_set = false;
  std::uint64_t done = 0;
  while (done < h.count) {
    std::size_t available = 0;
    const char* record = reader.peek(block, available);
    const auto n =
        static_cast<std::size_t>(std::min<std::uint64_t>(h.count - done, available / stride));
    if (n == 0) {
      fail(file, "header says " + std::to_string(h.count) +
                     " points but the file is truncated at point " + std::to_string(done) +
                     " (it shrank while being read)");
    }
    if (!origin_set) {
      cloud.origin = choose_origin(h, record, n, stride, swap);
      cloud.points.reserve(static_cast<std::size_t>(h.count));
      origin_set = true;
    }
    for (std::size_t i = 0; i < n; ++i, record += stride) {
      Eigen::Vector3d p;
      for (int k = 0; k < 3; ++k) p[k] = stored(h, record, k, swap);
      if (!p.allFinite()) {
        ++cloud.dropped_non_finite;
        continue;
      }
      const Eigen::Vector3d relative = p - cloud.origin;
      if (!(relative.cwiseAbs().maxCoeff() <= kMaxDistanceFromOrigin)) {
        fail(file, "point " + std::to_string(done + i) + " at (" + number(p.x()) + ", " +
                       number(p.y()) + ", " + number(p.z()) + ") lies more than 1e7 m from the " +
                       "origin (" + number(cloud.origin.x()) + ", " + number(cloud.origin.y()) +
                       ", " + number(cloud.origin.z()) +
                       "): the file spans more than float coordinates hold (corrupt point "
                       "record or scale?)");
      }
      cloud.points.push_back(relative.cast<float>());
    }
    reader.consume(n * stride);
    done += n;
  }
  if (!origin_set) cloud.origin = choose_origin(h, nullptr, 0, stride, swap);
  return cloud;
}

}  // namespace undergrowth::io
