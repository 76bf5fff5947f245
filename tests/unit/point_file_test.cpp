// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/io/point_file.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iterator>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <catch2/catch.hpp>

#include "support/temp_dir.hpp"

namespace fs = std::filesystem;
using undergrowth::io::PointCloudData;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// A fresh temporary directory per test, removed with its contents.
class TempDir : public undergrowth::testing::TempDir {
 public:
  TempDir() : undergrowth::testing::TempDir("undergrowth_io_test_") {}
};

fs::path fixture(const std::string& name) {
  return fs::path(UNDERGROWTH_IO_TEST_DATA) / name;
}

void write_bytes(const fs::path& file, const std::string& bytes) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  REQUIRE(out.good());
}

std::string read_bytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Appends the raw bytes of a value (tests run on little-endian hosts, checked below).
template <typename T>
void put(std::string& bytes, T value) {
  char raw[sizeof(T)];
  std::memcpy(raw, &value, sizeof(T));
  bytes.append(raw, sizeof(T));
}

bool host_is_little_endian() {
  const std::uint16_t probe = 1;
  unsigned char first = 0;
  std::memcpy(&first, &probe, 1);
  return first == 1;
}

// Runs `read` and checks it throws std::runtime_error whose message starts with the file's path
// and contains `problem`.
void check_error(const std::function<void()>& read,
                 const fs::path& file,
                 const std::string& problem) {
  try {
    read();
    FAIL_CHECK("no exception for " << file << " (expected '" << problem << "')");
  } catch (const std::runtime_error& e) {
    const std::string message = e.what();
    INFO("message: " << message);
    CHECK(message.rfind(file.string() + ": ", 0) == 0);
    CHECK(message.find(problem) != std::string::npos);
  }
}

void check_error(const fs::path& file, const std::string& problem) {
  check_error([&] { (void)undergrowth::io::read_points(file); }, file, problem);
}

std::vector<Eigen::Vector3f> random_points(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> coordinate(-50.0F, 50.0F);
  std::vector<Eigen::Vector3f> points(n);
  for (Eigen::Vector3f& p : points)
    p = Eigen::Vector3f(coordinate(rng), coordinate(rng), coordinate(rng));
  return points;
}

// Text with enough digits that every float parses back to itself.
std::string exact(float v) {
  std::ostringstream s;
  s << std::setprecision(std::numeric_limits<float>::max_digits10) << v;
  return s.str();
}

std::string ascii_ply(const std::vector<Eigen::Vector3f>& points) {
  std::string text = "ply\nformat ascii 1.0\nelement vertex " + std::to_string(points.size()) +
                     "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  for (const Eigen::Vector3f& p : points) {
    text += exact(p.x()) + " " + exact(p.y()) + " " + exact(p.z()) + "\n";
  }
  return text;
}

std::string pcd_header(const std::string& fields,
                       const std::string& size,
                       const std::string& type,
                       const std::string& count,
                       std::size_t n,
                       const std::string& data) {
  return "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS " + fields + "\nSIZE " +
         size + "\nTYPE " + type + "\nCOUNT " + count + "\nWIDTH " + std::to_string(n) +
         "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(n) + "\nDATA " + data +
         "\n";
}

// PCD binary with fields: intensity(F4) x(F4) rgb(U4) y(F4) z(F4) normal(F4 x3).
std::string binary_pcd(const std::vector<Eigen::Vector3f>& points) {
  std::string bytes = pcd_header("intensity x rgb y z normal", "4 4 4 4 4 4", "F F U F F F",
                                 "1 1 1 1 1 3", points.size(), "binary");
  for (const Eigen::Vector3f& p : points) {
    put(bytes, 0.5F);
    put(bytes, p.x());
    put(bytes, std::uint32_t{0xFF00FF});
    put(bytes, p.y());
    put(bytes, p.z());
    for (int k = 0; k < 3; ++k) put(bytes, 0.0F);
  }
  return bytes;
}

std::string kitti_bin(const std::vector<Eigen::Vector3f>& points) {
  std::string bytes;
  for (const Eigen::Vector3f& p : points) {
    put(bytes, p.x());
    put(bytes, p.y());
    put(bytes, p.z());
    put(bytes, 0.25F);
  }
  return bytes;
}

void check_same_points(const PointCloudData& cloud, const std::vector<Eigen::Vector3f>& expected) {
  REQUIRE(cloud.points.size() == expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    INFO("point " << i);
    CHECK(cloud.points[i] == expected[i]);  // exact: every writer here is lossless
  }
}

}  // namespace

TEST_CASE("The point-file tests run on a little-endian host", "[point_file]") {
  REQUIRE(host_is_little_endian());
}

TEST_CASE("write_ply then read_ply returns the same points", "[point_file]") {
  TempDir dir;
  const std::vector<Eigen::Vector3f> points = random_points(1000, 1);
  const fs::path file = dir / "cloud.ply";
  undergrowth::io::write_ply(file, points);
  const PointCloudData cloud = undergrowth::io::read_ply(file);
  check_same_points(cloud, points);
  CHECK(cloud.dropped_non_finite == 0);
  // 9 header lines then exactly 12 bytes per point: the documented binary layout.
  const std::string bytes = read_bytes(file);
  CHECK(bytes.rfind("ply\nformat binary_little_endian 1.0\n", 0) == 0);
  CHECK(bytes.size() - (bytes.find("end_header\n") + 11) == 12 * points.size());

  SECTION("an empty cloud round-trips too") {
    undergrowth::io::write_ply(file, {});
    CHECK(undergrowth::io::read_ply(file).points.empty());
  }
}

TEST_CASE("write_ply names the file it cannot write", "[point_file]") {
  TempDir dir;
  const fs::path file = dir / "no_such_dir" / "cloud.ply";
  check_error([&] { undergrowth::io::write_ply(file, random_points(3, 2)); }, file,
              "cannot open for writing");
}

TEST_CASE("Every format reads the same cloud identically", "[point_file]") {
  // Oracle: one random cloud written in each format by independent test code.
  TempDir dir;
  const std::vector<Eigen::Vector3f> points = random_points(257, 3);
  write_bytes(dir / "a.ply", ascii_ply(points));
  undergrowth::io::write_ply(dir / "b.ply", points);
  write_bytes(dir / "c.pcd", binary_pcd(points));
  std::string ascii_pcd = pcd_header("x y z", "4 4 4", "F F F", "1 1 1", points.size(), "ascii");
  std::string xyz = "# x y z\n";
  for (const Eigen::Vector3f& p : points) {
    ascii_pcd += exact(p.x()) + " " + exact(p.y()) + " " + exact(p.z()) + "\n";
    xyz += exact(p.x()) + " " + exact(p.y()) + " " + exact(p.z()) + "\n";
  }
  write_bytes(dir / "d.pcd", ascii_pcd);
  write_bytes(dir / "e.bin", kitti_bin(points));
  write_bytes(dir / "f.xyz", xyz);
  for (const std::string name : {"a.ply", "b.ply", "c.pcd", "d.pcd", "e.bin", "f.xyz"}) {
    INFO(name);
    check_same_points(undergrowth::io::read_points(dir / name), points);
  }
}

TEST_CASE("read_points chooses the reader by extension, case-insensitively", "[point_file]") {
  TempDir dir;
  const std::vector<Eigen::Vector3f> points = random_points(5, 4);
  undergrowth::io::write_ply(dir / "UPPER.PLY", points);
  write_bytes(dir / "scan.BIN", kitti_bin(points));
  write_bytes(dir / "scan.Xyz", "1 2 3\n");
  check_same_points(undergrowth::io::read_points(dir / "UPPER.PLY"), points);
  check_same_points(undergrowth::io::read_points(dir / "scan.BIN"), points);
  CHECK(undergrowth::io::read_points(dir / "scan.Xyz").points.size() == 1);
  CHECK(undergrowth::io::is_point_file("a/b/c.PcD"));
  CHECK_FALSE(undergrowth::io::is_point_file("a/b/c.png"));
  CHECK_FALSE(undergrowth::io::is_point_file("a/b/ply"));
  write_bytes(dir / "scan.e57", "ASTM-E57");
  check_error(dir / "scan.e57", "unsupported point-file extension '.e57'");
}

TEST_CASE("ASCII PLY skips extra properties and elements before and after the vertices",
          "[point_file]") {
  const fs::path file = fixture("faces_ascii.ply");
  const PointCloudData cloud = undergrowth::io::read_points(file);
  check_same_points(
      cloud,
      {{0.0F, 0.0F, 1.5F}, {1.0F, 0.0F, -2.25F}, {0.0F, 1.0F, 3.0F}, {15.0F, -4.0F, 0.125F}});
  CHECK(cloud.dropped_non_finite == 0);
}

TEST_CASE("Binary PLY skips list properties in other elements and in the vertex element",
          "[point_file]") {
  TempDir dir;
  const fs::path file = dir / "mesh.ply";
  std::string bytes =
      "ply\nformat binary_little_endian 1.0\n"
      "element face 2\nproperty list uchar int vertex_indices\nproperty ushort flags\n"
      "element vertex 3\nproperty uchar red\nproperty float x\nproperty list ushort double tags\n"
      "property float y\nproperty float z\nproperty short label\n"
      "element material 1\nproperty list int char name\n"
      "end_header\n";
  put(bytes, std::uint8_t{3});  // face 0: 3 indices + flags
  for (int i : {0, 1, 2}) put(bytes, std::int32_t{i});
  put(bytes, std::uint16_t{7});
  put(bytes, std::uint8_t{0});  // face 1: empty list + flags
  put(bytes, std::uint16_t{8});
  const std::vector<Eigen::Vector3f> points = random_points(3, 5);
  for (std::size_t i = 0; i < points.size(); ++i) {
    put(bytes, std::uint8_t{200});
    put(bytes, points[i].x());
    put(bytes, static_cast<std::uint16_t>(i));  // i tags
    for (std::size_t k = 0; k < i; ++k) put(bytes, 1.0e300);
    put(bytes, points[i].y());
    put(bytes, points[i].z());
    put(bytes, std::int16_t{-3});
  }
  put(bytes, std::int32_t{4});
  bytes += "wood";
  write_bytes(file, bytes);
  check_same_points(undergrowth::io::read_ply(file), points);

  SECTION("a negative list length is an error, not a huge skip") {
    std::string bad = bytes;
    bad[bad.size() - 8] = '\xff';  // material name length -> negative int32
    bad[bad.size() - 5] = '\xff';
    write_bytes(file, bad);
    check_error(file, "negative list length");
  }
}

TEST_CASE("PLY with double-precision coordinates reads in both encodings", "[point_file]") {
  TempDir dir;
  const fs::path binary = dir / "double.ply";
  std::string bytes =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\n"
      "property double x\nproperty float64 y\nproperty float z\nproperty uchar alpha\n"
      "end_header\n";
  const double xs[3] = {0.1, -2.5, 1.0e6};
  for (double x : xs) {
    put(bytes, x);
    put(bytes, -x);
    put(bytes, static_cast<float>(2.0 * x));
    put(bytes, std::uint8_t{1});
  }
  write_bytes(binary, bytes);
  const PointCloudData cloud = undergrowth::io::read_ply(binary);
  REQUIRE(cloud.points.size() == 3);
  for (int i = 0; i < 3; ++i) {
    CHECK(cloud.points[static_cast<std::size_t>(i)] ==
          Eigen::Vector3f(static_cast<float>(xs[i]), static_cast<float>(-xs[i]),
                          static_cast<float>(2.0 * xs[i])));
  }

  const fs::path ascii = dir / "double_ascii.ply";
  write_bytes(ascii,
              "ply\r\nformat ascii 1.0\r\nelement vertex 2\r\nproperty double x\r\n"
              "property double y\r\nproperty double z\r\nend_header\r\n"
              "0.1 0.2 0.30000000000000004\r\n+1e2 -1E-2 7\r\n");
  check_same_points(undergrowth::io::read_ply(ascii), {{0.1F, 0.2F, 0.3F}, {100.0F, -0.01F, 7.0F}});
}

TEST_CASE("PCD reads x y z among other fields, not first, in ascii and binary", "[point_file]") {
  SECTION("ascii fixture with intensity first, rgb, a COUNT 3 field and a NaN point") {
    const PointCloudData cloud = undergrowth::io::read_points(fixture("intensity_first.pcd"));
    check_same_points(cloud,
                      {{1.0F, 2.0F, 3.0F}, {-1.0F, -2.0F, -3.0F}, {10.5F, 20.25F, -30.125F}});
    CHECK(cloud.dropped_non_finite == 1);
  }
  SECTION("binary with F8 coordinates and padding fields") {
    TempDir dir;
    const fs::path file = dir / "double.pcd";
    std::string bytes =
        pcd_header("_ z label y x", "1 8 2 8 8", "U F I F F", "3 1 1 1 1", 2, "binary");
    const double coords[2][3] = {{0.1, 0.2, 0.3}, {-7.0, 8.5, 1e-3}};
    for (const auto& c : coords) {
      bytes += "pad";
      put(bytes, c[2]);
      put(bytes, std::int16_t{-1});
      put(bytes, c[1]);
      put(bytes, c[0]);
    }
    write_bytes(file, bytes);
    const PointCloudData cloud = undergrowth::io::read_pcd(file);
    REQUIRE(cloud.points.size() == 2);
    for (std::size_t i = 0; i < 2; ++i) {
      CHECK(cloud.points[i] ==
            Eigen::Vector3d(coords[i][0], coords[i][1], coords[i][2]).cast<float>());
    }
  }
}

TEST_CASE(".xyz reads comments, blank lines, commas and extra columns", "[point_file]") {
  TempDir dir;
  const fs::path file = dir / "scan.xyz";
  write_bytes(file,
              "# exported by a scanner\n"
              "\n"
              "1 2 3\n"
              "  4.5\t-5.5   6e-1  0.7 128 label  # trailing comment\n"
              "7,8,9,255\r\n"
              "   \n"
              "# done\n"
              "-1 -2 -3");
  check_same_points(
      undergrowth::io::read_xyz(file),
      {{1.0F, 2.0F, 3.0F}, {4.5F, -5.5F, 0.6F}, {7.0F, 8.0F, 9.0F}, {-1.0F, -2.0F, -3.0F}});
}

TEST_CASE("Non-finite points are dropped and counted in every format", "[point_file]") {
  TempDir dir;
  const std::vector<Eigen::Vector3f> with_bad = {{1.0F, 2.0F, 3.0F},  {kNaN, 0.0F, 0.0F},
                                                 {4.0F, 5.0F, 6.0F},  {0.0F, kInf, 0.0F},
                                                 {0.0F, 0.0F, -kInf}, {7.0F, 8.0F, 9.0F}};
  const std::vector<Eigen::Vector3f> good = {
      {1.0F, 2.0F, 3.0F}, {4.0F, 5.0F, 6.0F}, {7.0F, 8.0F, 9.0F}};
  undergrowth::io::write_ply(dir / "a.ply", with_bad);
  write_bytes(dir / "b.pcd", binary_pcd(with_bad));
  write_bytes(dir / "c.bin", kitti_bin(with_bad));
  const std::string text = "1 2 3\nnan 0 0\n4 5 6\n0 inf 0\n0 0 -inf\n7 8 9\n";
  write_bytes(dir / "d.xyz", text);
  write_bytes(dir / "e.pcd", pcd_header("x y z", "4 4 4", "F F F", "1 1 1", 6, "ascii") + text);
  write_bytes(dir / "f.ply",
              "ply\nformat ascii 1.0\nelement vertex 6\nproperty float x\nproperty float y\n"
              "property float z\nend_header\n" +
                  text);
  // A double beyond float range is not finite as a float either.
  std::string big =
      "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty double x\n"
      "property double y\nproperty double z\nend_header\n";
  for (double v : {1.0e300, 1.0}) {
    put(big, v);
    put(big, 0.0);
    put(big, 0.0);
  }
  write_bytes(dir / "g.ply", big);
  for (const std::string name : {"a.ply", "b.pcd", "c.bin", "d.xyz", "e.pcd", "f.ply"}) {
    INFO(name);
    const PointCloudData cloud = undergrowth::io::read_points(dir / name);
    check_same_points(cloud, good);
    CHECK(cloud.dropped_non_finite == 3);
  }
  const PointCloudData cloud = undergrowth::io::read_points(dir / "g.ply");
  check_same_points(cloud, {{1.0F, 0.0F, 0.0F}});
  CHECK(cloud.dropped_non_finite == 1);
}

TEST_CASE("Missing, empty and unreadable files give errors naming the file", "[point_file]") {
  TempDir dir;
  for (const std::string ext : {".ply", ".pcd", ".bin", ".xyz"}) {
    INFO(ext);
    check_error(dir / ("missing" + ext), "cannot open");
    write_bytes(dir / ("empty" + ext), "");
    check_error(dir / ("empty" + ext), "empty file");
    fs::create_directory(dir / ("folder" + ext));
    check_error(dir / ("folder" + ext), "not a regular file");
  }
}

TEST_CASE("Garbage files are rejected with a header error, never read as points", "[point_file]") {
  TempDir dir;
  std::mt19937 rng(6);
  std::uniform_int_distribution<int> byte(0, 255);
  std::string garbage(4096, '\0');
  for (char& c : garbage) c = static_cast<char>(byte(rng));
  write_bytes(dir / "garbage.ply", garbage);
  write_bytes(dir / "garbage.pcd", garbage);
  write_bytes(dir / "garbage.xyz", "this is not\na point cloud\n");
  check_error(dir / "garbage.ply", "bad magic");
  check_error(dir / "garbage.pcd", "bad header");
  check_error(dir / "garbage.xyz", "non-numeric token 'this' at line 1");
}

TEST_CASE("Truncated binary payloads are errors that say how far the file goes", "[point_file]") {
  TempDir dir;
  const std::vector<Eigen::Vector3f> points = random_points(10, 7);
  SECTION("binary PLY") {
    const fs::path file = dir / "cut.ply";
    undergrowth::io::write_ply(file, points);
    std::string bytes = read_bytes(file);
    bytes.resize(bytes.size() - 12 * 3 - 6);  // 6.5 vertices left
    write_bytes(file, bytes);
    check_error(file, "header says 10 vertices but the file is truncated at vertex 6");
  }
  SECTION("binary PLY whose face element after the vertices is cut") {
    const fs::path file = dir / "cut_faces.ply";
    std::string bytes =
        "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\n"
        "property float y\nproperty float z\nelement face 2\n"
        "property list uchar int vertex_indices\nend_header\n";
    for (int k = 0; k < 3; ++k) put(bytes, 1.0F);
    put(bytes, std::uint8_t{3});
    for (int i : {0, 0, 0}) put(bytes, std::int32_t{i});
    put(bytes, std::uint8_t{3});
    put(bytes, std::int32_t{0});
    write_bytes(file, bytes);
    check_error(file, "header says 2 'face' elements but the file is truncated at element 1");
  }
  SECTION("binary PCD") {
    const fs::path file = dir / "cut.pcd";
    std::string bytes = binary_pcd(points);
    bytes.resize(bytes.size() - 40 * 2 - 1);  // 7.975 points left
    write_bytes(file, bytes);
    check_error(file, "header says 10 points but the file is truncated at point 7");
  }
  SECTION("KITTI .bin with a partial record") {
    const fs::path file = dir / "cut.bin";
    std::string bytes = kitti_bin(points);
    bytes.resize(bytes.size() - 5);
    write_bytes(file, bytes);
    check_error(file, "size 155 bytes is not a multiple of 16");
  }
}

TEST_CASE("Headers that promise more points than the file holds are errors", "[point_file]") {
  TempDir dir;
  SECTION("ASCII PLY") {
    const fs::path file = dir / "short.ply";
    write_bytes(file,
                "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n"
                "property float z\nend_header\n1 2 3\n4 5 6\n7 8 9\n");
    check_error(file, "header says 5 vertices but the file is truncated at vertex 3");
  }
  SECTION("ASCII PCD") {
    const fs::path file = dir / "short.pcd";
    write_bytes(file, pcd_header("x y z", "4 4 4", "F F F", "1 1 1", 4, "ascii") + "1 2 3\n");
    check_error(file, "header says 4 points but the file is truncated at point 1");
  }
  SECTION("a vertex count far beyond the file size fails fast, without a huge allocation") {
    const fs::path file = dir / "huge.ply";
    write_bytes(file,
                "ply\nformat binary_little_endian 1.0\nelement vertex 18446744073709551615\n"
                "property float x\nproperty float y\nproperty float z\nend_header\n0123456789ab");
    check_error(file, "truncated at vertex 1");
    write_bytes(file,
                "ply\nformat ascii 1.0\nelement vertex 999999999999\n"
                "property float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n");
    check_error(file, "truncated at vertex 1");
  }
}

TEST_CASE("Headers that declare fewer points than the file holds are errors", "[point_file]") {
  // A reader stopping at the declared count would silently drop the rest of the cloud.
  TempDir dir;
  const std::vector<Eigen::Vector3f> points = random_points(10, 9);
  SECTION("binary PLY") {
    const fs::path file = dir / "more.ply";
    undergrowth::io::write_ply(file, points);
    std::string bytes = read_bytes(file);
    const std::string count = "element vertex 10\n";
    bytes.replace(bytes.find(count), count.size(), "element vertex 7\n");
    write_bytes(file, bytes);
    check_error(file, "header says 7 vertices but 36 bytes are left over after them");
  }
  SECTION("binary PLY with a face element after the vertices") {
    const fs::path file = dir / "more_faces.ply";
    std::string bytes =
        "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\n"
        "property float y\nproperty float z\nelement face 1\n"
        "property list uchar int vertex_indices\nend_header\n";
    for (int k = 0; k < 3; ++k) put(bytes, 1.0F);
    for (int face = 0; face < 2; ++face) {
      put(bytes, std::uint8_t{3});
      for (int i : {0, 0, 0}) put(bytes, std::int32_t{i});
    }
    write_bytes(file, bytes);
    check_error(file, "header says 1 vertices and 1 'face' elements but 13 bytes are left over");
  }
  SECTION("ASCII PLY") {
    const fs::path file = dir / "more_ascii.ply";
    write_bytes(file,
                "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                "property float z\nend_header\n1 2 3\n4 5 6\n7 8 9\n10 11 12\n");
    check_error(file, "header says 2 vertices but 15 bytes are left over after them");
  }
  SECTION("binary PCD") {
    const fs::path file = dir / "more.pcd";
    std::string bytes = binary_pcd(points);
    const std::string width = "WIDTH 10\n";
    const std::string total = "POINTS 10\n";
    bytes.replace(bytes.find(width), width.size(), "WIDTH 8\n");
    bytes.replace(bytes.find(total), total.size(), "POINTS 8\n");
    write_bytes(file, bytes);
    check_error(file, "header says 8 points but 64 bytes are left over after them");
  }
  SECTION("ASCII PCD") {
    const fs::path file = dir / "more_ascii.pcd";
    write_bytes(file,
                pcd_header("x y z", "4 4 4", "F F F", "1 1 1", 1, "ascii") + "1 2 3\n4 5 6\n");
    check_error(file, "header says 1 points but 6 bytes are left over after them");
  }
  SECTION("KITTI .bin: a size that is not whole records") {
    const fs::path file = dir / "more.bin";
    write_bytes(file, kitti_bin(points) + std::string(3, '\0'));
    check_error(file, "size 163 bytes is not a multiple of 16");
  }
  SECTION("trailing blank lines after ASCII payloads are fine") {
    const fs::path ply = dir / "blank.ply";
    write_bytes(ply, ascii_ply(points) + "\n  \n\r\n");
    check_same_points(undergrowth::io::read_points(ply), points);
    const fs::path pcd = dir / "blank.pcd";
    write_bytes(pcd, pcd_header("x y z", "4 4 4", "F F F", "1 1 1", 1, "ascii") + "1 2 3\n\n \n");
    CHECK(undergrowth::io::read_points(pcd).points.size() == 1);
  }
}

TEST_CASE("Missing or unsupported coordinate properties are named", "[point_file]") {
  TempDir dir;
  const std::string ply_start = "ply\nformat binary_little_endian 1.0\nelement vertex 1\n";
  const fs::path file = dir / "bad.ply";
  write_bytes(file, ply_start + "property float x\nproperty float y\nend_header\n");
  check_error(file, "missing vertex property 'z'");
  write_bytes(file,
              ply_start + "property uchar x\nproperty float y\nproperty float z\nend_header\n");
  check_error(file, "unsupported type for vertex property 'x': uchar");
  write_bytes(file, ply_start +
                        "property float x\nproperty list uchar float y\nproperty float z\n"
                        "end_header\n");
  check_error(file, "unsupported type for vertex property 'y': list uchar float");
  write_bytes(file, "ply\nformat ascii 1.0\nelement face 1\nproperty int a\nend_header\n1\n");
  check_error(file, "no 'vertex' element");

  const fs::path pcd = dir / "bad.pcd";
  write_bytes(pcd, pcd_header("x y", "4 4", "F F", "1 1", 1, "ascii") + "1 2\n");
  check_error(pcd, "missing field 'z'");
  write_bytes(pcd, pcd_header("x y z", "1 4 4", "U F F", "1 1 1", 1, "ascii") + "1 2 3\n");
  check_error(pcd, "unsupported type for field 'x': U1");
  write_bytes(pcd, pcd_header("x y z", "4 4 4", "F F F", "1 2 1", 1, "ascii") + "1 2 3 4\n");
  check_error(pcd, "unsupported type for field 'y': F4 COUNT 2");
}

TEST_CASE("Unsupported encodings are rejected by name", "[point_file]") {
  TempDir dir;
  const fs::path ply = dir / "big_endian.ply";
  write_bytes(ply,
              "ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float x\n"
              "property float y\nproperty float z\nend_header\n0123456789ab");
  check_error(ply, "unsupported format binary_big_endian");
  const fs::path pcd = dir / "compressed.pcd";
  write_bytes(pcd, pcd_header("x y z", "4 4 4", "F F F", "1 1 1", 1, "binary_compressed") +
                       std::string(16, '\0'));
  check_error(pcd, "unsupported format DATA binary_compressed");
  write_bytes(pcd, "VERSION 0.5\nFIELDS x y z\n");
  check_error(pcd, "unsupported PCD version '0.5'");
}

TEST_CASE("Malformed headers and text payloads name the line", "[point_file]") {
  TempDir dir;
  const fs::path ply = dir / "bad.ply";
  const std::string header =
      "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\n"
      "property float y\nproperty float z\n";
  write_bytes(ply, header);
  check_error(ply, "no 'end_header' line");
  write_bytes(ply, header + "end_header\n1 2 3\n4 five 6\n");
  check_error(ply, "non-numeric token 'five' at line 9");
  write_bytes(ply, header + "end_header\n1 2 3\n4 5\n");
  check_error(ply, "too few values at line 9");
  write_bytes(ply, header + "end_header\n1 2 3 4\n4 5 6\n");
  check_error(ply, "too many values at line 8");
  write_bytes(ply, "ply\nformat ascii 1.0\nelement vertex two\nend_header\n");
  check_error(ply, "bad header at line 3: element count 'two'");
  write_bytes(ply, "ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n");
  check_error(ply, "bad header at line 4: unknown property type 'float128'");
  write_bytes(ply, "ply\nelement vertex 1\nproperty float x\nend_header\n");
  check_error(ply, "no 'format' line");

  const fs::path pcd = dir / "bad.pcd";
  write_bytes(pcd, pcd_header("x y z", "4 4 4", "F F F", "1 1 1", 2, "ascii") + "1 2 3\n1 2 x\n");
  check_error(pcd, "non-numeric token 'x' at line 13");
  write_bytes(pcd, pcd_header("x y z", "4 4 4", "F F F", "1 1 1", 1, "ascii") + "1 2 3 4\n");
  check_error(pcd, "expected 3 values at line 12");
  write_bytes(pcd,
              "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 1\n"
              "POINTS 3\nDATA ascii\n");
  check_error(pcd, "POINTS 3 != WIDTH * HEIGHT = 2");
  write_bytes(pcd, "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n");
  check_error(pcd, "different lengths");
  write_bytes(pcd, "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\n");
  check_error(pcd, "no DATA line");

  const fs::path xyz = dir / "bad.xyz";
  write_bytes(xyz, "1 2 3\n# comment\n4 5\n");
  check_error(xyz, "expected at least 3 numbers (x y z) at line 3, got 2");
  write_bytes(xyz, "1 2 3\n1 2 3abc\n");
  check_error(xyz, "non-numeric token '3abc' at line 2");
}

TEST_CASE("Every truncation and random byte corruptions of a file are read or rejected cleanly",
          "[point_file]") {
  // Robustness property: for each prefix of a valid file, and for random single bytes replaced, a
  // reader either returns points or throws std::runtime_error; it never crashes, hangs or throws
  // anything else (run under ASan in CI). Every strict prefix must throw.
  TempDir dir;
  const std::vector<Eigen::Vector3f> points = random_points(4, 8);
  std::string faces =
      "ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n";
  for (const Eigen::Vector3f& p : points) {
    put(faces, p.x());
    put(faces, p.y());
    put(faces, p.z());
  }
  put(faces, std::uint8_t{3});
  for (int i : {0, 1, 2}) put(faces, std::int32_t{i});
  const std::string pcd_ascii =
      pcd_header("x y z", "4 4 4", "F F F", "1 1 1", 2, "ascii") + "1 2 3\n4 5 6\n";
  const std::vector<std::pair<std::string, std::string>> files = {{"a.ply", faces},
                                                                  {"b.ply", ascii_ply(points)},
                                                                  {"c.pcd", binary_pcd(points)},
                                                                  {"d.pcd", pcd_ascii},
                                                                  {"e.bin", kitti_bin(points)}};
  // A fresh name per variant: rewriting one file in place can make the file system flush it
  // every time (ext4's replace-via-truncate heuristic), which is slow on a busy disk.
  int variant = 0;
  const auto fresh = [&](const std::string& name) {
    return dir / (std::to_string(variant++) + "_" + name);
  };
  for (const auto& [name, bytes] : files) {
    for (std::size_t length = 0; length < bytes.size(); ++length) {
      const fs::path file = fresh(name);
      write_bytes(file, bytes.substr(0, length));
      bool threw = false;
      try {
        (void)undergrowth::io::read_points(file);
      } catch (const std::runtime_error&) {
        threw = true;
      }
      // Text formats may lose only trailing characters of the last number ("6\n" -> ""), and
      // a KITTI scan cut at a record boundary is a smaller valid scan.
      const bool text = name == "b.ply" || name == "d.pcd";
      const bool record_boundary = name == "e.bin" && length % 16 == 0 && length > 0;
      if (!text && !record_boundary) {
        INFO(name << " cut to " << length << " of " << bytes.size() << " bytes");
        CHECK(threw);
      }
    }
    // 150 single-byte corruptions at random positions (fixed seed), with bytes that break
    // structure: NUL, newline, blank, a digit, 0xff.
    std::mt19937 rng(10);
    std::uniform_int_distribution<std::size_t> position(0, bytes.size() - 1);
    const char replacements[] = {'\0', '\n', ' ', '9', '\xff'};
    std::uniform_int_distribution<std::size_t> replacement(0, std::size(replacements) - 1);
    for (int trial = 0; trial < 150; ++trial) {
      std::string corrupt = bytes;
      corrupt[position(rng)] = replacements[replacement(rng)];
      const fs::path file = fresh(name);
      write_bytes(file, corrupt);
      try {
        const PointCloudData cloud = undergrowth::io::read_points(file);
        CHECK(cloud.points.size() + cloud.dropped_non_finite <= 1000);
      } catch (const std::runtime_error&) {
      }
    }
  }
}

TEST_CASE("Reading a large binary PLY", "[.benchmark][point_file]") {
  TempDir dir;
  const std::vector<Eigen::Vector3f> points = random_points(2000000, 9);
  const fs::path ply = dir / "big.ply";
  const fs::path pcd = dir / "big.pcd";
  const fs::path bin = dir / "big.bin";
  undergrowth::io::write_ply(ply, points);
  write_bytes(pcd, binary_pcd(points));
  write_bytes(bin, kitti_bin(points));
  BENCHMARK("read_ply 2M points") {
    return undergrowth::io::read_ply(ply).points.size();
  };
  BENCHMARK("read_pcd binary 2M points") {
    return undergrowth::io::read_pcd(pcd).points.size();
  };
  BENCHMARK("read_kitti_bin 2M points") {
    return undergrowth::io::read_kitti_bin(bin).points.size();
  };
}
