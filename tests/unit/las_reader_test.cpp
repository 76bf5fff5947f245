// SPDX-License-Identifier: BSD-3-Clause
// io::read_las: round trips against LAS files written here, LAZ, and malformed headers/payloads.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <catch2/catch.hpp>

#include "support/las_writer.hpp"
#include "support/temp_dir.hpp"
#include "undergrowth/io/point_file.hpp"

namespace fs = std::filesystem;
using undergrowth::io::PointCloudData;
using undergrowth::testing::LasFile;
using namespace undergrowth::testing::las_field;  // header field offsets, kRecordBytes

namespace {

class TempDir : public undergrowth::testing::TempDir {
 public:
  TempDir() : undergrowth::testing::TempDir("undergrowth_las_test_") {}
};

bool host_is_little_endian() {
  const std::uint16_t probe = 1;
  unsigned char first = 0;
  std::memcpy(&first, &probe, 1);
  return first == 1;
}

// Writes the raw (little-endian: checked by each test) bytes of `value` at `at`.
template <typename T>
void poke(std::string& bytes, std::size_t at, T value) {
  REQUIRE(at + sizeof(T) <= bytes.size());
  std::memcpy(&bytes[at], &value, sizeof(T));
}

// UTM-sized points (zone 32N-like: x ~ 5e5 m, y ~ 5.4e6 m, z ~ 300 m) over a 200 m field.
std::vector<Eigen::Vector3d> utm_points(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 200.0), h(0.0, 20.0);
  std::vector<Eigen::Vector3d> points(n);
  for (auto& p : points) p = Eigen::Vector3d(512345.0 + u(rng), 5412345.0 + u(rng), 300.0 + h(rng));
  return points;
}

LasFile utm_file(unsigned minor, unsigned format, std::size_t n = 200) {
  LasFile las;
  las.minor = minor;
  las.format = format;
  las.offset = Eigen::Vector3d(500000.0, 5400000.0, 0.0);
  las.points = utm_points(n, 17 + format);
  return las;
}

void write_bytes(const fs::path& file, const std::string& bytes) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  REQUIRE(out.good());
}

// Every point read back within 1 mm of the double value its record stands for, as origin + point,
// and the origin a whole-metre value at the header's minimum bounds.
void check_round_trip(const LasFile& las, const PointCloudData& cloud) {
  REQUIRE(cloud.points.size() == las.points.size());
  CHECK(cloud.dropped_non_finite == 0);
  const Eigen::Vector3d lo = las.min_bound();
  for (int k = 0; k < 3; ++k) CHECK(cloud.origin[k] == std::floor(lo[k]));
  double worst = 0.0;
  for (std::size_t i = 0; i < las.points.size(); ++i) {
    const Eigen::Vector3d back = cloud.origin + cloud.points[i].cast<double>();
    worst = std::max(worst, (back - las.stored(las.points[i])).cwiseAbs().maxCoeff());
  }
  INFO("worst error " << worst << " m");
  CHECK(worst < 1e-3);
}

// `read` throws std::runtime_error starting with "<file>: " and containing every `parts`.
void check_error(const std::function<void()>& read,
                 const fs::path& file,
                 const std::vector<std::string>& parts) {
  try {
    read();
    FAIL_CHECK("no exception for " << file << " (expected '" << parts.front() << "')");
  } catch (const std::runtime_error& e) {
    const std::string message = e.what();
    INFO("message: " << message);
    CHECK(message.rfind(file.string() + ": ", 0) == 0);
    for (const std::string& part : parts) CHECK(message.find(part) != std::string::npos);
  }
}

// Writes `bytes` as `name` and checks that both read_las and read_points reject it.
void check_rejected(const TempDir& dir,
                    const std::string& name,
                    const std::string& bytes,
                    const std::vector<std::string>& parts) {
  const fs::path file = dir / name;
  write_bytes(file, bytes);
  check_error([&] { (void)undergrowth::io::read_las(file); }, file, parts);
  check_error([&] { (void)undergrowth::io::read_points(file); }, file, parts);
}

}  // namespace

TEST_CASE("LAS formats 0, 1, 3 and 6 round-trip UTM coordinates to < 1 mm", "[las]") {
  REQUIRE(host_is_little_endian());
  TempDir dir;
  for (const auto& [minor, format] : std::vector<std::pair<unsigned, unsigned>>{
           {2, 0}, {2, 1}, {2, 3}, {4, 6}, {0, 0}, {3, 1}, {4, 10}}) {
    INFO("LAS 1." << minor << " format " << format);
    LasFile las = utm_file(minor, format);
    las.vlr_bytes = 54 + 16;  // one VLR header and its payload, skipped
    const fs::path file = dir / ("f" + std::to_string(format) + ".las");
    write_bytes(file, las.bytes());
    const PointCloudData cloud = undergrowth::io::read_las(file);
    check_round_trip(las, cloud);
    // Float alone keeps millimetres near the origin only: the points are small numbers.
    for (const auto& p : cloud.points) CHECK(p.cwiseAbs().maxCoeff() < 250.0F);
    check_round_trip(las, undergrowth::io::read_points(file));
  }
}

TEST_CASE("LAS records longer than the format's (extra bytes) are skipped", "[las]") {
  TempDir dir;
  LasFile las = utm_file(4, 1);
  las.record_length = kRecordBytes[1] + 13;  // 13 extra bytes per point
  write_bytes(dir / "extra.las", las.bytes());
  check_round_trip(las, undergrowth::io::read_las(dir / "extra.las"));
  las.format = 7;
  las.record_length = kRecordBytes[7] + 4;
  write_bytes(dir / "extra7.LAS", las.bytes());
  check_round_trip(las, undergrowth::io::read_points(dir / "extra7.LAS"));
}

TEST_CASE("LAS 1.4 takes the 64-bit count when the legacy count is 0", "[las]") {
  TempDir dir;
  LasFile las = utm_file(4, 6, 37);
  las.legacy_count = false;
  const std::string bytes = las.bytes();
  {
    std::uint32_t legacy = 1;
    std::memcpy(&legacy, &bytes[kLegacyCount], 4);
    REQUIRE(legacy == 0);
  }
  write_bytes(dir / "count64.las", bytes);
  check_round_trip(las, undergrowth::io::read_las(dir / "count64.las"));
  // Format 1 with both counts (the legacy one set): the same points.
  las.format = 1;
  las.legacy_count = true;
  write_bytes(dir / "both.las", las.bytes());
  check_round_trip(las, undergrowth::io::read_las(dir / "both.las"));
  // The counts disagree.
  std::string lie = las.bytes();
  poke<std::uint64_t>(lie, kCount64, 36);
  check_rejected(dir, "counts.las", lie, {"legacy point count 37", "64-bit point count 36"});
}

TEST_CASE("LAS origin falls back to the first point when the header's bounds are garbage",
          "[las]") {
  TempDir dir;
  LasFile las = utm_file(2, 0, 20);
  const Eigen::Vector3d first = las.stored(las.points[0]);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<std::pair<std::string, std::function<void(std::string&)>>> corruptions = {
      {"NaN min x",
       [&](std::string& b) {
         poke<double>(b, kMin, nan);
       }},
      {"inf max z",
       [&](std::string& b) {
         poke<double>(b, kMax + 32, std::numeric_limits<double>::infinity());
       }},
      {"zero bounds",
       [&](std::string& b) {
         for (int k = 0; k < 3; ++k) {
           poke<double>(b, kMin + 16 * k, 0.0);
           poke<double>(b, kMax + 16 * k, 0.0);
         }
       }},
      {"min > max",
       [&](std::string& b) {
         poke<double>(b, kMin + 16, 6e6);
       }},
      {"huge", [&](std::string& b) {
         poke<double>(b, kMin, -1e300);
         poke<double>(b, kMax, 1e300);
       }}};
  for (const auto& [what, corrupt] : corruptions) {
    INFO(what);
    std::string bytes = las.bytes();
    corrupt(bytes);
    write_bytes(dir / "bounds.las", bytes);
    const PointCloudData cloud = undergrowth::io::read_las(dir / "bounds.las");
    REQUIRE(cloud.origin.allFinite());
    for (int k = 0; k < 3; ++k) CHECK(cloud.origin[k] == std::floor(first[k]));
    REQUIRE(cloud.points.size() == las.points.size());
    for (std::size_t i = 0; i < las.points.size(); ++i) {
      const Eigen::Vector3d back = cloud.origin + cloud.points[i].cast<double>();
      CHECK((back - las.stored(las.points[i])).cwiseAbs().maxCoeff() < 1e-3);
    }
  }
}

TEST_CASE("LAS: non-finite points are dropped and counted, points beyond 1e7 m reject the file",
          "[las]") {
  TempDir dir;
  LasFile las;
  las.points = {{1.0, 2.0, 3.0}, {4.0, 5.0, 6.0}, {7.0, 8.0, 9.0}};
  las.scale = Eigen::Vector3d(1.0, 1.0, 1.0);
  std::string bytes = las.bytes();
  // x scale 1e306: raw 0 is the offset, raw 1 is 1e306 m away (finite), raw 1e6 overflows to inf.
  const std::size_t points_at = 227;
  poke<double>(bytes, kScale, 1e306);
  poke<std::int32_t>(bytes, points_at, 0);
  poke<std::int32_t>(bytes, points_at + 20, 0);
  poke<std::int32_t>(bytes, points_at + 40, 1000000);
  write_bytes(dir / "huge.las", bytes);
  const PointCloudData cloud = undergrowth::io::read_las(dir / "huge.las");
  CHECK(cloud.points.size() == 2);
  CHECK(cloud.dropped_non_finite == 1);
  CHECK(cloud.origin.allFinite());
  // A finite point 1e306 m away: rejected, naming the point.
  poke<std::int32_t>(bytes, points_at + 40, 1);
  check_rejected(dir, "far.las", bytes, {"point 2 at", "more than 1e7 m from the origin"});
  // 2e7 m with a unit scale, still finite in float but beyond float's metre.
  LasFile wide;
  wide.scale = Eigen::Vector3d(0.01, 0.01, 0.01);
  wide.offset = Eigen::Vector3d(0.0, 0.0, 0.0);
  wide.points = {{0.0, 0.0, 0.0}, {0.0, 2.1e7, 0.0}};
  check_rejected(dir, "wide.las", wide.bytes(), {"point 1 at", "1e7 m"});
}

TEST_CASE("LAS 1.3/1.4 waveform data and EVLRs after the points are allowed", "[las]") {
  TempDir dir;
  // 1.3: waveform data right after the points.
  LasFile las = utm_file(3, 1, 10);
  std::string bytes = las.bytes();
  poke<std::uint64_t>(bytes, kWaveform, bytes.size());
  bytes += std::string(100, 'W');
  write_bytes(dir / "waveform.las", bytes);
  check_round_trip(las, undergrowth::io::read_las(dir / "waveform.las"));
  // 1.4: an EVLR after the points.
  LasFile las14 = utm_file(4, 6, 10);
  std::string bytes14 = las14.bytes();
  poke<std::uint64_t>(bytes14, kEvlr, bytes14.size());
  poke<std::uint32_t>(bytes14, kEvlr + 8, 1);
  bytes14 += std::string(60 + 30, 'E');
  write_bytes(dir / "evlr.las", bytes14);
  check_round_trip(las14, undergrowth::io::read_las(dir / "evlr.las"));
  // Bytes between the points and the EVLRs are left over.
  std::string gap = las14.bytes();
  poke<std::uint64_t>(gap, kEvlr, gap.size() + 7);
  gap += std::string(7 + 90, 'G');
  check_rejected(dir, "gap.las", gap, {"header says 10 points", "7 bytes are left over"});
  // A waveform start inside the points allows nothing.
  std::string inside = las.bytes();
  poke<std::uint64_t>(inside, kWaveform, inside.size() - 20);
  inside += std::string(5, 'W');
  check_rejected(dir, "inside.las", inside, {"header says 10 points", "5 bytes are left over"});
}

TEST_CASE("LAZ files and compressed LAS point formats get a clear error", "[las]") {
  TempDir dir;
  const LasFile las = utm_file(2, 1, 5);
  const std::string expected =
      "compressed LAS (LAZ) is not supported; decompress it first (e.g. `laszip -i in.laz -o "
      "out.las`)";
  // A valid LAS payload named .laz, and a .LAZ that is not LAS at all.
  check_rejected(dir, "scan.laz", las.bytes(), {expected});
  check_rejected(dir, "scan.LAZ", "not a las file", {expected});
  CHECK(undergrowth::io::is_point_file("a/scan.LAZ"));
  CHECK(undergrowth::io::is_point_file("a/scan.Las"));
  // LASzip sets bit 7 of the point data format id.
  std::string bytes = las.bytes();
  bytes[kFormat] = static_cast<char>(1 | 0x80);
  check_rejected(dir, "compressed.las", bytes, {expected});
}

TEST_CASE("malformed LAS headers are rejected naming the file and the problem", "[las]") {
  TempDir dir;
  const LasFile las = utm_file(2, 3, 4);
  const std::string good = las.bytes();
  const auto mutated = [&](const std::function<void(std::string&)>& change) {
    std::string b = good;
    change(b);
    return b;
  };
  check_rejected(dir, "short12.las", good.substr(0, 226), {"226 bytes", "LAS 1.2 header (227"});
  check_rejected(dir, "short3.las", "LAS", {"3 bytes", "shorter than a LAS header"});
  {
    const LasFile l13 = utm_file(3, 1, 0);
    check_rejected(dir, "short13.las", l13.bytes().substr(0, 234), {"LAS 1.3 header (235"});
    const LasFile l14 = utm_file(4, 1, 0);
    check_rejected(dir, "short14.las", l14.bytes().substr(0, 374), {"LAS 1.4 header (375"});
  }
  check_rejected(dir, "sig.las", mutated([](std::string& b) { b[3] = 'X'; }),
                 {"bad signature 'LASX'", "expected 'LASF'"});
  check_rejected(dir, "v15.las", mutated([](std::string& b) { b[kVersionMinor] = 5; }),
                 {"unsupported LAS version 1.5"});
  check_rejected(dir, "v20.las", mutated([](std::string& b) { b[kVersionMajor] = 2; }),
                 {"unsupported LAS version 2.2"});
  check_rejected(dir, "hsize.las",
                 mutated([](std::string& b) { poke<std::uint16_t>(b, kHeaderSize, 200); }),
                 {"header size 200 is smaller than the LAS 1.2 header (227"});
  check_rejected(dir, "offset_in.las",
                 mutated([](std::string& b) { poke<std::uint32_t>(b, kOffsetToPoints, 100); }),
                 {"offset to point data 100 is inside the header"});
  check_rejected(dir, "offset_out.las", mutated([&](std::string& b) {
                   poke<std::uint32_t>(b, kOffsetToPoints,
                                       static_cast<std::uint32_t>(good.size() + 1));
                 }),
                 {"offset to point data " + std::to_string(good.size() + 1),
                  "beyond the end of the file (" + std::to_string(good.size()) + " bytes)"});
  check_rejected(dir, "format11.las", mutated([](std::string& b) { b[kFormat] = 11; }),
                 {"unknown point data format 11"});
  check_rejected(dir, "format6_12.las", mutated([](std::string& b) { b[kFormat] = 6; }),
                 {"point data format 6 needs LAS 1.4"});
  check_rejected(dir, "reclen.las",
                 mutated([](std::string& b) { poke<std::uint16_t>(b, kRecordLength, 33); }),
                 {"record length 33 is smaller than format 3's 34 bytes"});
  check_rejected(dir, "scale0.las",
                 mutated([](std::string& b) { poke<double>(b, kScale + 8, 0.0); }),
                 {"y scale 0 is zero or not finite"});
  check_rejected(dir, "scalenan.las", mutated([](std::string& b) {
                   poke<double>(b, kScale + 16, std::numeric_limits<double>::quiet_NaN());
                 }),
                 {"z scale nan is zero or not finite"});
  check_rejected(dir, "scaleinf.las", mutated([](std::string& b) {
                   poke<double>(b, kScale, std::numeric_limits<double>::infinity());
                 }),
                 {"x scale inf"});
  check_rejected(dir, "offsetinf.las", mutated([](std::string& b) {
                   poke<double>(b, kOffset, -std::numeric_limits<double>::infinity());
                 }),
                 {"x offset -inf is not finite"});
}

TEST_CASE("LAS payloads shorter or longer than declared are rejected with both sizes", "[las]") {
  TempDir dir;
  const LasFile las = utm_file(2, 3, 4);
  const std::string good = las.bytes();
  std::string more = good;
  poke<std::uint32_t>(more, kLegacyCount, 5);
  check_rejected(
      dir, "count_up.las", more,
      {"header says 5 points of 34 bytes", "only 136 bytes follow", "point data offset 227"});
  check_rejected(dir, "cut.las", good.substr(0, good.size() - 1),
                 {"header says 4 points of 34 bytes", "only 135 bytes"});
  // A count of 2^32-1 with a tiny file: rejected before any allocation.
  std::string huge = good;
  poke<std::uint32_t>(huge, kLegacyCount, 0xFFFFFFFFU);
  check_rejected(dir, "huge_count.las", huge, {"header says 4294967295 points"});
  // LAS 1.4 with a 64-bit count near 2^64.
  LasFile l14 = utm_file(4, 6, 3);
  l14.legacy_count = false;
  std::string huge64 = l14.bytes();
  poke<std::uint64_t>(huge64, kCount64, ~std::uint64_t{0});
  check_rejected(dir, "huge64.las", huge64, {"header says 18446744073709551615 points"});
  // More bytes than the declared points.
  std::string fewer = good;
  poke<std::uint32_t>(fewer, kLegacyCount, 3);
  check_rejected(dir, "count_down.las", fewer, {"header says 3 points but 34 bytes are left over"});
  check_rejected(dir, "tail.las", good + "x", {"header says 4 points but 1 bytes are left over"});
}

TEST_CASE("LAS with no points gives an empty cloud at the header's bounds", "[las]") {
  TempDir dir;
  std::string bytes = utm_file(4, 0, 0).bytes();
  const Eigen::Vector3d lo(512345.25, 5412345.75, 301.5);
  for (int k = 0; k < 3; ++k) {
    poke<double>(bytes, kMin + 16 * k, lo[k]);
    poke<double>(bytes, kMax + 16 * k, lo[k] + 10.0);
  }
  write_bytes(dir / "empty.las", bytes);
  const PointCloudData cloud = undergrowth::io::read_las(dir / "empty.las");
  CHECK(cloud.points.empty());
  CHECK(cloud.dropped_non_finite == 0);
  CHECK(cloud.origin == Eigen::Vector3d(512345.0, 5412345.0, 301.0));
}

TEST_CASE("every truncated prefix of a LAS file is rejected with the path first", "[las]") {
  TempDir dir;
  for (const auto& [minor, format] :
       std::vector<std::pair<unsigned, unsigned>>{{2, 1}, {3, 0}, {4, 6}}) {
    LasFile las = utm_file(minor, format, 3);
    las.vlr_bytes = 10;
    const std::string bytes = las.bytes();
    const fs::path file = dir / "prefix.las";
    for (std::size_t n = 0; n < bytes.size(); ++n) {
      INFO("LAS 1." << minor << " prefix of " << n << " bytes");
      write_bytes(file, bytes.substr(0, n));
      try {
        (void)undergrowth::io::read_points(file);
        FAIL_CHECK("accepted");
      } catch (const std::runtime_error& e) {
        const std::string message = e.what();
        if (message.rfind(file.string() + ": ", 0) != 0) FAIL_CHECK(message);
      }
    }
    write_bytes(file, bytes);
    CHECK(undergrowth::io::read_points(file).points.size() == 3);
  }
}
