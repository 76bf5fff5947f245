// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Point-cloud file readers and a PLY writer (compiled: link undergrowth::io).
///
/// Supported formats (docs/dataset-format.md, "Point files"):
/// - PLY: `ascii` and `binary_little_endian`; the `vertex` element's `x y z` properties as
///   `float`/`float32` or `double`/`float64`. Other vertex properties and other elements
///   (faces with list properties, ...) are skipped, whatever their types.
/// - PCD v0.7: `DATA ascii` and `DATA binary`; fields `x y z` of TYPE F, SIZE 4 or 8, COUNT 1, in
///   any position among other fields. `binary_compressed` is rejected as unsupported.
/// - KITTI `.bin`: packed little-endian float32 records `x y z intensity` (16 bytes each).
/// - `.xyz`: text, one point per line, `x y z` then optional extra columns (ignored); separators
///   are blanks or commas; `#` starts a comment; blank lines are skipped.
/// - LAS 1.0-1.4 (`.las`): point data record formats 0-10, X Y Z only (other fields, extra bytes
///   of a longer record, VLRs, waveform data and EVLRs are skipped). Coordinates are the int32
///   records times the header's scale plus its offset, in double, returned relative to
///   `PointCloudData::origin`: the header's min x y z rounded down to whole metres, or, when
///   those bounds are not finite, not ordered or do not hold the first finite point, that point
///   rounded down. A file with a finite point more than 1e7 m from the origin (on any axis) is
///   rejected. Compressed LAS (`.laz`, or a format id with bit 7 or 6 set, as LASzip writes) is
///   rejected with a message saying to decompress it first.
///
/// Coordinates are returned as stored (the file's frame, metres by convention), minus `origin`
/// (zero except for LAS). Points with a NaN or infinite coordinate are dropped and counted, never
/// returned.
///
/// Every failure throws std::runtime_error whose message starts with the file path followed by
/// ": " and names the problem (cannot open, empty file, bad header, truncated payload, missing or
/// unsupported property, unsupported format, non-numeric token at a line). A reader never returns
/// a partial cloud: a PLY or PCD file holding more than its header declares (bytes, or non-blank
/// lines, after the last declared element) is rejected too, with the declared counts and the
/// number of bytes left over; so is a LAS file with bytes after its points, unless they are the
/// waveform data or EVLRs its header points to. Binary payloads are read in one bulk read.

#include <cstddef>
#include <filesystem>
#include <vector>

#include <Eigen/Core>

namespace undergrowth::io {

/// The finite points of a file, plus how many non-finite ones were dropped. A stored point is
/// `origin + points[i]` (in double): readers of formats that carry large coordinates (LAS, with
/// its scale and offset) subtract an origin so that float keeps millimetres; the other readers
/// leave `origin` at zero and return the coordinates as stored.
struct PointCloudData {
  std::vector<Eigen::Vector3f> points;  ///< Finite points only, in file order, minus `origin`.
  std::size_t dropped_non_finite = 0;   ///< Points with a NaN/inf coordinate (dropped).
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  ///< Added to every point, in double [m].
};

/// True when `file`'s extension names a format read_points() reads: .ply .pcd .bin .xyz .las,
/// and .laz, which read_points() rejects with a clear message (case-insensitive).
[[nodiscard]] bool is_point_file(const std::filesystem::path& file);

/// Reads `file`, choosing the reader by extension (.ply .pcd .bin .xyz .las .laz,
/// case-insensitive).
/// @throws std::runtime_error for another extension or any reader failure.
PointCloudData read_points(const std::filesystem::path& file);

/// PLY, `ascii` or `binary_little_endian` (`binary_big_endian` is rejected).
PointCloudData read_ply(const std::filesystem::path& file);

/// PCD v0.7, `DATA ascii` or `DATA binary` (`binary_compressed` is rejected).
PointCloudData read_pcd(const std::filesystem::path& file);

/// KITTI velodyne scan: float32 `x y z intensity` records; intensity is ignored.
/// @throws std::runtime_error when the size is not a positive multiple of 16 bytes.
PointCloudData read_kitti_bin(const std::filesystem::path& file);

/// Text `x y z [extra columns...]` per line.
PointCloudData read_xyz(const std::filesystem::path& file);

/// LAS 1.0-1.4, point data record formats 0-10; points relative to the returned `origin`.
/// @throws std::runtime_error "<file>: compressed LAS (LAZ) is not supported; ..." for a `.laz`
/// file or a compressed format id, and for a malformed header or payload.
PointCloudData read_las(const std::filesystem::path& file);

/// Writes a binary little-endian PLY with one `vertex` element of `float x y z` (non-finite
/// points are written as they are). Replaces `file` atomically (undergrowth/io/atomic_file.hpp).
/// @throws std::runtime_error naming `file` when it cannot be written.
void write_ply(const std::filesystem::path& file, const std::vector<Eigen::Vector3f>& points);

}  // namespace undergrowth::io
