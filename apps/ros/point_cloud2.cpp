// SPDX-License-Identifier: BSD-3-Clause
#include "ros/point_cloud2.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <stdexcept>

#include <sensor_msgs/PointField.h>

namespace undergrowth::ros1 {
namespace {

std::string datatype_name(std::uint8_t type) {
  using F = sensor_msgs::PointField;
  switch (type) {
    case F::INT8:
      return "INT8";
    case F::UINT8:
      return "UINT8";
    case F::INT16:
      return "INT16";
    case F::UINT16:
      return "UINT16";
    case F::INT32:
      return "INT32";
    case F::UINT32:
      return "UINT32";
    case F::FLOAT32:
      return "FLOAT32";
    case F::FLOAT64:
      return "FLOAT64";
    default:
      return "datatype " + std::to_string(type);
  }
}

}  // namespace

StridedPointView view_of(const sensor_msgs::PointCloud2& cloud, const std::string& what) {
  const auto fail = [&what](const std::string& problem) {
    throw std::runtime_error(what + ": " + problem);
  };
  if (cloud.is_bigendian) fail("big-endian PointCloud2 data is not supported");
  std::optional<sensor_msgs::PointField> xyz[3];
  for (const sensor_msgs::PointField& f : cloud.fields) {
    for (int a = 0; a < 3; ++a) {
      if (f.name == std::string(1, static_cast<char>('x' + a))) xyz[a] = f;
    }
  }
  for (int a = 0; a < 3; ++a) {
    const std::string name(1, static_cast<char>('x' + a));
    if (!xyz[a]) fail("the PointCloud2 has no field '" + name + "'");
    const std::uint8_t type = xyz[a]->datatype;
    if (type != sensor_msgs::PointField::FLOAT32 && type != sensor_msgs::PointField::FLOAT64) {
      fail("field '" + name + "' is " + datatype_name(type) +
           ", only FLOAT32 and FLOAT64 coordinates are supported");
    }
    if (type != xyz[0]->datatype) {
      fail("fields x, y, z have different datatypes (" + datatype_name(xyz[0]->datatype) + ", " +
           datatype_name(type) + "); they must be the same");
    }
    if (xyz[a]->count != 1) {
      fail("field '" + name + "' has count " + std::to_string(xyz[a]->count) + ", expected 1");
    }
  }
  const std::size_t width = cloud.width;
  const std::size_t height = cloud.height;
  const std::size_t step = cloud.point_step;
  if (height > 1 && cloud.row_step != width * step) {
    fail("rows are padded (row_step " + std::to_string(cloud.row_step) + " != width " +
         std::to_string(width) + " x point_step " + std::to_string(step) + "): not supported");
  }
  const std::size_t count = width * height;
  if (count > 0 && (step == 0 || cloud.data.size() / step < count)) {
    fail("data holds " + std::to_string(cloud.data.size()) + " bytes, the header declares " +
         std::to_string(count) + " points of " + std::to_string(step) + " bytes");
  }
  const FieldType type = xyz[0]->datatype == sensor_msgs::PointField::FLOAT32 ? FieldType::kFloat32
                                                                              : FieldType::kFloat64;
  try {
    return make_strided_view(cloud.data.data(), count, step, xyz[0]->offset, xyz[1]->offset,
                             xyz[2]->offset, type);
  } catch (const std::invalid_argument& e) {
    fail(e.what());
  }
  return {};  // not reached
}

io::PointCloudData to_point_cloud_data(const StridedPointView& view) {
  io::PointCloudData out;
  out.points.reserve(view.count);
  for (std::size_t i = 0; i < view.count; ++i) {
    const Eigen::Vector3d p = traits::PointSource<StridedPointView>::point(view, i);
    if (p.allFinite()) {
      out.points.push_back(p.cast<float>());
    } else {
      ++out.dropped_non_finite;
    }
  }
  return out;
}

sensor_msgs::PointCloud2 make_xyz_cloud(const std::vector<Eigen::Vector3f>& points) {
  sensor_msgs::PointCloud2 cloud;
  cloud.height = 1;
  cloud.width = static_cast<std::uint32_t>(points.size());
  for (int a = 0; a < 3; ++a) {
    sensor_msgs::PointField f;
    f.name = std::string(1, static_cast<char>('x' + a));
    f.offset = static_cast<std::uint32_t>(4 * a);
    f.datatype = sensor_msgs::PointField::FLOAT32;
    f.count = 1;
    cloud.fields.push_back(f);
  }
  cloud.is_bigendian = false;
  cloud.point_step = 12;
  cloud.row_step = cloud.point_step * cloud.width;
  cloud.is_dense = true;
  cloud.data.resize(points.size() * 12);
  for (std::size_t i = 0; i < points.size(); ++i) {
    std::memcpy(cloud.data.data() + 12 * i, points[i].data(), 12);
  }
  return cloud;
}

}  // namespace undergrowth::ros1
