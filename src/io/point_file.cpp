// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/io/point_file.hpp"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "io_support.hpp"
#include "undergrowth/io/atomic_file.hpp"

namespace undergrowth::io {

bool is_point_file(const std::filesystem::path& file) {
  const std::string ext = internal::lower_extension(file);
  return ext == ".ply" || ext == ".pcd" || ext == ".bin" || ext == ".xyz" || ext == ".las" ||
         ext == ".laz";
}

PointCloudData read_points(const std::filesystem::path& file) {
  const std::string ext = internal::lower_extension(file);
  if (ext == ".ply") return read_ply(file);
  if (ext == ".pcd") return read_pcd(file);
  if (ext == ".bin") return read_kitti_bin(file);
  if (ext == ".xyz") return read_xyz(file);
  if (ext == ".las" || ext == ".laz") return read_las(file);  // .laz: rejected by read_las
  internal::fail(file, "unsupported point-file extension '" + file.extension().string() +
                           "' (expected .ply, .pcd, .bin, .xyz or .las)");
}

PointCloudData read_kitti_bin(const std::filesystem::path& file) {
  constexpr std::size_t kRecordBytes = 4 * sizeof(float);  // x y z intensity
  internal::FileReader reader(file);
  if (reader.size() % kRecordBytes != 0) {
    internal::fail(file, "size " + std::to_string(reader.size()) +
                             " bytes is not a multiple of 16 (KITTI .bin holds float32 x y z "
                             "intensity records); the file is truncated or not a KITTI scan");
  }
  const std::uint64_t n = reader.size() / kRecordBytes;
  const bool swap = !internal::host_is_little_endian();
  PointCloudData cloud;
  cloud.points.reserve(static_cast<std::size_t>(n));
  std::uint64_t done = 0;
  while (done < n) {
    std::size_t available = 0;
    const char* record = reader.peek(std::size_t{1} << 20, available);
    const auto block =
        static_cast<std::size_t>(std::min<std::uint64_t>(n - done, available / kRecordBytes));
    if (block == 0) {
      internal::fail(file, "the file is truncated at record " + std::to_string(done) +
                               " (it shrank while being read)");
    }
    for (std::size_t i = 0; i < block; ++i, record += kRecordBytes) {
      internal::add_point(cloud, internal::load_little_endian<float>(record, swap),
                          internal::load_little_endian<float>(record + 4, swap),
                          internal::load_little_endian<float>(record + 8, swap));
    }
    reader.consume(block * kRecordBytes);
    done += block;
  }
  return cloud;
}

PointCloudData read_xyz(const std::filesystem::path& file) {
  internal::FileReader reader(file);
  PointCloudData cloud;
  std::string_view line;
  std::vector<std::string_view> tokens;
  while (reader.next_line(line)) {
    const std::size_t hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    // Commas separate like blanks ("x, y, z" and CSV-style exports).
    internal::split_blanks(line, tokens, /*commas=*/true);
    if (tokens.empty()) continue;
    const auto at_line = [&] {
      return " at line " + std::to_string(reader.line_number());
    };
    if (tokens.size() < 3) {
      internal::fail(file, "expected at least 3 numbers (x y z)" + at_line() + ", got " +
                               std::to_string(tokens.size()));
    }
    double xyz[3] = {0.0, 0.0, 0.0};
    for (std::size_t k = 0; k < 3; ++k) {
      if (!internal::parse_double(tokens[k], xyz[k])) {
        internal::fail(file, "non-numeric token " + internal::quote_token(tokens[k]) + at_line());
      }
    }
    internal::add_point(cloud, xyz[0], xyz[1], xyz[2]);
  }
  return cloud;
}

void write_ply(const std::filesystem::path& file, const std::vector<Eigen::Vector3f>& points) {
  const std::string header =
      "ply\n"
      "format binary_little_endian 1.0\n"
      "comment written by undergrowth\n"
      "element vertex " +
      std::to_string(points.size()) +
      "\n"
      "property float x\n"
      "property float y\n"
      "property float z\n"
      "end_header\n";
  std::string payload(points.size() * 3 * sizeof(float), '\0');
  const bool swap = !internal::host_is_little_endian();
  char* out = payload.data();
  for (const Eigen::Vector3f& p : points) {
    for (int k = 0; k < 3; ++k, out += sizeof(float)) {
      const float v = p[k];
      char raw[sizeof(float)];
      std::memcpy(raw, &v, sizeof(float));
      if (swap) std::reverse(raw, raw + sizeof(float));
      std::memcpy(out, raw, sizeof(float));
    }
  }
  AtomicFile output(file);
  output.write(header.data(), header.size());
  output.write(payload.data(), payload.size());
  output.commit();
}

}  // namespace undergrowth::io
