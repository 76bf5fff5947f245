// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// A non-owning view over interleaved point records (a ROS PointCloud2's data, a PCL cloud, any
/// array of structs), read in place without copying.

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>

#include <Eigen/Core>

#include "undergrowth/traits/point_source.hpp"

namespace undergrowth {

/// Coordinate storage type of a StridedPointView field.
enum class FieldType { kFloat32, kFloat64 };

/// Interleaved records: record i starts at `data + i * stride` bytes, and its x, y, z are stored
/// at byte offsets `offset_x`, `offset_y`, `offset_z` within the record, each of type `type`.
/// The view does not own `data`; the buffer must outlive it. Unaligned fields are fine (read with
/// memcpy). Host byte order.
struct StridedPointView {
  const std::uint8_t* data = nullptr;
  std::size_t count = 0;     ///< Number of records.
  std::size_t stride = 0;    ///< Bytes from one record to the next (ROS: point_step).
  std::size_t offset_x = 0;  ///< Byte offset of x within a record.
  std::size_t offset_y = 4;
  std::size_t offset_z = 8;
  FieldType type = FieldType::kFloat32;

  /// @throws std::invalid_argument when data is null with count > 0, or a field would run past
  /// the end of its record.
  void validate() const {
    const std::size_t width = type == FieldType::kFloat32 ? 4 : 8;
    if (count > 0 && data == nullptr) {
      throw std::invalid_argument("StridedPointView: data is null but count is " +
                                  std::to_string(count));
    }
    for (const std::size_t offset : {offset_x, offset_y, offset_z}) {
      if (offset + width > stride) {
        throw std::invalid_argument("StridedPointView: field at byte offset " +
                                    std::to_string(offset) + " runs past the record stride " +
                                    std::to_string(stride));
      }
    }
  }

  /// Reads one coordinate of record `i`.
  [[nodiscard]] double field(std::size_t i, std::size_t offset) const noexcept {
    const std::uint8_t* at = data + i * stride + offset;
    if (type == FieldType::kFloat32) {
      float v = 0.0F;
      std::memcpy(&v, at, sizeof v);
      return static_cast<double>(v);
    }
    double v = 0.0;
    std::memcpy(&v, at, sizeof v);
    return v;
  }
};

/// Makes a validated view (throws std::invalid_argument on an impossible layout).
inline StridedPointView make_strided_view(const void* data,
                                          std::size_t count,
                                          std::size_t stride,
                                          std::size_t offset_x,
                                          std::size_t offset_y,
                                          std::size_t offset_z,
                                          FieldType type = FieldType::kFloat32) {
  StridedPointView view{
      static_cast<const std::uint8_t*>(data), count, stride, offset_x, offset_y, offset_z, type};
  view.validate();
  return view;
}

namespace traits {
template <>
struct PointSource<StridedPointView> {
  static std::size_t size(const StridedPointView& v) { return v.count; }
  static Eigen::Vector3d point(const StridedPointView& v, std::size_t i) {
    return {v.field(i, v.offset_x), v.field(i, v.offset_y), v.field(i, v.offset_z)};
  }
};
}  // namespace traits

}  // namespace undergrowth
