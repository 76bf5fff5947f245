// SPDX-License-Identifier: BSD-3-Clause
#include "undergrowth/traits/point_source.hpp"

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <vector>

#include <Eigen/Core>
#include <catch2/catch.hpp>

#include "undergrowth/traits/eigen.hpp"
#include "undergrowth/traits/strided.hpp"

namespace ut = undergrowth::traits;

struct LidarScan {  // a user type: packed x y z plus a confidence
  std::vector<float> xyz;
  std::vector<float> confidence;
};

template <>
struct undergrowth::traits::PointSource<LidarScan> {
  static std::size_t size(const LidarScan& s) { return s.xyz.size() / 3; }
  static Eigen::Vector3d point(const LidarScan& s, std::size_t i) {
    return Eigen::Vector3f(s.xyz[3 * i], s.xyz[3 * i + 1], s.xyz[3 * i + 2]).cast<double>();
  }
  static double weight(const LidarScan& s, std::size_t i) { return s.confidence[i]; }
};

static_assert(ut::is_point_source_v<LidarScan>);
static_assert(ut::has_weight<LidarScan>::value);
static_assert(ut::is_point_source_v<std::vector<Eigen::Vector3f>>);
static_assert(ut::is_point_source_v<std::vector<Eigen::Vector4d>>);
static_assert(ut::is_point_source_v<Eigen::Matrix3Xd>);
static_assert(ut::is_point_source_v<undergrowth::StridedPointView>);
static_assert(!ut::is_point_source_v<std::vector<double>>);
static_assert(!ut::is_point_source_v<int>);
static_assert(!ut::has_weight<std::vector<Eigen::Vector3d>>::value);

TEMPLATE_TEST_CASE("Eigen vector adaptors return every point in order",
                   "[traits]",
                   std::vector<Eigen::Vector3f>,
                   std::vector<Eigen::Vector3d>,
                   std::vector<Eigen::Vector4f>,
                   std::vector<Eigen::Vector4d>) {
  TestType points(5);
  for (std::size_t i = 0; i < points.size(); ++i) {
    points[i].setConstant(static_cast<typename TestType::value_type::Scalar>(i));
    points[i].x() = static_cast<typename TestType::value_type::Scalar>(10 + i);
  }
  REQUIRE(ut::size(points) == 5);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d p = ut::point(points, i);
    CHECK(p.x() == Approx(10.0 + static_cast<double>(i)));
    CHECK(p.y() == Approx(static_cast<double>(i)));
    CHECK(p.z() == Approx(static_cast<double>(i)));
    CHECK(ut::weight(points, i) == 1.0);
  }
}

TEMPLATE_TEST_CASE("Eigen 3xN adaptors read one point per column",
                   "[traits]",
                   Eigen::Matrix3Xf,
                   Eigen::Matrix3Xd) {
  TestType m(3, 4);
  m.setRandom();
  REQUIRE(ut::size(m) == 4);
  for (Eigen::Index c = 0; c < m.cols(); ++c) {
    const Eigen::Vector3d p = ut::point(m, static_cast<std::size_t>(c));
    CHECK(p.isApprox(m.col(c).template cast<double>()));
  }
}

TEST_CASE("A user type adapts through one specialisation, weights included", "[traits]") {
  const LidarScan scan{{1.F, 2.F, 3.F, 4.F, 5.F, 6.F}, {0.25F, 0.75F}};
  REQUIRE(ut::size(scan) == 2);
  CHECK(ut::point(scan, 1).isApprox(Eigen::Vector3d(4, 5, 6)));
  CHECK(ut::weight(scan, 0) == Approx(0.25));
}

namespace {
#pragma pack(push, 1)
struct InterleavedRecord {  // like a PointCloud2 with x y z, a gap, intensity and ring
  float x;
  float y;
  float z;
  std::uint8_t pad[4];
  float intensity;
  std::uint16_t ring;
};
#pragma pack(pop)
}  // namespace

TEST_CASE("The strided view reads an interleaved buffer in place", "[traits]") {
  std::vector<InterleavedRecord> records(3);
  for (std::size_t i = 0; i < records.size(); ++i) {
    records[i] = {static_cast<float>(i),
                  static_cast<float>(2 * i),
                  static_cast<float>(3 * i),
                  {0, 0, 0, 0},
                  99.F,
                  7};
  }
  const auto view = undergrowth::make_strided_view(
      records.data(), records.size(), sizeof(InterleavedRecord), offsetof(InterleavedRecord, x),
      offsetof(InterleavedRecord, y), offsetof(InterleavedRecord, z));
  REQUIRE(ut::size(view) == 3);
  for (std::size_t i = 0; i < 3; ++i) {
    const auto d = static_cast<double>(i);
    CHECK(ut::point(view, i).isApprox(Eigen::Vector3d(d, 2 * d, 3 * d)));
  }
  records[1].z = 42.F;  // no copy: the view sees the change
  CHECK(ut::point(view, 1).z() == 42.0);
}

TEST_CASE("The strided view reads doubles at unaligned offsets", "[traits]") {
  std::vector<std::uint8_t> buffer(2 * 27, 0);
  for (std::size_t i = 0; i < 2; ++i) {
    for (std::size_t k = 0; k < 3; ++k) {
      const double v = 0.5 + static_cast<double>(10 * i + k);
      std::memcpy(buffer.data() + i * 27 + 3 + 8 * k, &v, sizeof v);
    }
  }
  const auto view = undergrowth::make_strided_view(buffer.data(), 2, 27, 3, 11, 19,
                                                   undergrowth::FieldType::kFloat64);
  CHECK(ut::point(view, 1).isApprox(Eigen::Vector3d(10.5, 11.5, 12.5)));
}

TEST_CASE("The strided view rejects impossible layouts", "[traits]") {
  float data[3] = {0.F, 0.F, 0.F};
  CHECK_THROWS_AS(undergrowth::make_strided_view(data, 1, 8, 0, 4, 8), std::invalid_argument);
  CHECK_THROWS_AS(undergrowth::make_strided_view(nullptr, 2, 12, 0, 4, 8), std::invalid_argument);
  CHECK_NOTHROW(undergrowth::make_strided_view(nullptr, 0, 12, 0, 4, 8));
}
