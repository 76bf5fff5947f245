// SPDX-License-Identifier: BSD-3-Clause
// PCD v0.7 reader: DATA ascii and DATA binary; fields x y z as F4 or F8 (COUNT 1).

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "io_support.hpp"
#include "undergrowth/io/point_file.hpp"

namespace undergrowth::io {

namespace {

using internal::fail;

struct PcdField {
  std::string name;
  std::size_t size = 4;   // bytes per value
  char type = 'F';        // I, U or F
  std::size_t count = 1;  // values per point
};

enum class PcdData { kAscii, kBinary };

struct PcdHeader {
  std::vector<PcdField> fields;
  std::uint64_t points = 0;
  PcdData data = PcdData::kAscii;
};

std::uint64_t parse_positive_or_zero(const std::filesystem::path& file,
                                     const std::string& at,
                                     std::string_view keyword,
                                     std::string_view token) {
  std::uint64_t value = 0;
  if (!internal::parse_count(token, value)) {
    fail(file, at + std::string(keyword) + " " + internal::quote_token(token) +
                   " is not a non-negative integer");
  }
  return value;
}

// Reads the header lines up to and including DATA; the reader is left at the payload.
PcdHeader parse_header(internal::FileReader& reader) {
  const std::filesystem::path& file = reader.path();
  std::string_view line;
  std::vector<std::string_view> tokens;
  PcdHeader header;
  std::vector<std::string_view> names, sizes, types, counts;
  bool have_fields = false, have_size = false, have_type = false, have_count = false;
  std::optional<std::uint64_t> width, height, points;
  while (reader.next_line(line, 65536)) {
    const std::string at = "bad header at line " + std::to_string(reader.line_number()) + ": ";
    internal::split_blanks(line, tokens);
    if (tokens.empty() || tokens[0].front() == '#') continue;
    const std::string_view keyword = tokens[0];
    const std::vector<std::string_view> values(tokens.begin() + 1, tokens.end());
    if (keyword == "VERSION") {
      if (values.size() != 1 || (values[0] != "0.7" && values[0] != ".7")) {
        fail(file, "unsupported PCD version " +
                       internal::quote_token(values.empty() ? "" : values[0]) + " (expected 0.7)");
      }
    } else if (keyword == "FIELDS" || keyword == "COLUMNS") {
      names = values;
      have_fields = true;
    } else if (keyword == "SIZE") {
      sizes = values;
      have_size = true;
    } else if (keyword == "TYPE") {
      types = values;
      have_type = true;
    } else if (keyword == "COUNT") {
      counts = values;
      have_count = true;
    } else if (keyword == "WIDTH" || keyword == "HEIGHT" || keyword == "POINTS") {
      if (values.size() != 1) fail(file, at + "expected '" + std::string(keyword) + " <n>'");
      const std::uint64_t n = parse_positive_or_zero(file, at, keyword, values[0]);
      (keyword == "WIDTH" ? width : keyword == "HEIGHT" ? height : points) = n;
    } else if (keyword == "VIEWPOINT") {
      continue;  // sensor pose; points are returned as stored
    } else if (keyword == "DATA") {
      if (values.size() != 1) fail(file, at + "expected 'DATA ascii|binary'");
      if (values[0] == "ascii") {
        header.data = PcdData::kAscii;
      } else if (values[0] == "binary") {
        header.data = PcdData::kBinary;
      } else if (values[0] == "binary_compressed") {
        fail(file,
             "unsupported format DATA binary_compressed (re-save it as binary or ascii, "
             "e.g. pcl_convert_pcd_ascii_binary)");
      } else {
        fail(file, at + "unknown DATA format " + internal::quote_token(values[0]));
      }

      // Everything is known: check the header is consistent.
      if (!have_fields || names.empty()) fail(file, "bad header: no FIELDS line");
      if (!have_size) fail(file, "bad header: no SIZE line");
      if (!have_type) fail(file, "bad header: no TYPE line");
      if (sizes.size() != names.size() || types.size() != names.size() ||
          (have_count && counts.size() != names.size())) {
        fail(file, "bad header: FIELDS, SIZE, TYPE and COUNT have different lengths");
      }
      for (std::size_t i = 0; i < names.size(); ++i) {
        PcdField field;
        field.name = std::string(names[i]);
        std::uint64_t size = 0;
        if (!internal::parse_count(sizes[i], size) ||
            (size != 1 && size != 2 && size != 4 && size != 8)) {
          fail(file, "bad header: SIZE of field '" + field.name + "' is " +
                         internal::quote_token(sizes[i]) + " (expected 1, 2, 4 or 8)");
        }
        field.size = static_cast<std::size_t>(size);
        if (types[i] != "F" && types[i] != "I" && types[i] != "U") {
          fail(file, "bad header: TYPE of field '" + field.name + "' is " +
                         internal::quote_token(types[i]) + " (expected F, I or U)");
        }
        field.type = types[i][0];
        if (have_count) {
          std::uint64_t count = 0;
          if (!internal::parse_count(counts[i], count) || count == 0 || count > (1U << 20)) {
            fail(file, "bad header: COUNT of field '" + field.name + "' is " +
                           internal::quote_token(counts[i]));
          }
          field.count = static_cast<std::size_t>(count);
        }
        header.fields.push_back(field);
      }
      if (!width) fail(file, "bad header: no WIDTH line");
      const std::uint64_t h = height.value_or(1);
      if (h != 0 && *width > UINT64_MAX / h) fail(file, "bad header: WIDTH * HEIGHT overflows");
      if (points && *points != *width * h) {
        fail(file, "bad header: POINTS " + std::to_string(*points) +
                       " != WIDTH * HEIGHT = " + std::to_string(*width * h));
      }
      header.points = points.value_or(*width * h);
      return header;
    } else {
      fail(file,
           at + "unknown keyword " + internal::quote_token(keyword) + " (not a PCD v0.7 file?)");
    }
  }
  fail(file, "bad header: no DATA line (not a PCD file?)");
}

// Index of x, y, z among the fields, and their byte / value offsets within one point.
struct PcdLayout {
  std::size_t field[3] = {0, 0, 0};
  std::size_t byte_offset[3] = {0, 0, 0};
  std::size_t value_offset[3] = {0, 0, 0};
  std::size_t point_bytes = 0;
  std::size_t point_values = 0;
};

PcdLayout find_layout(const std::filesystem::path& file, const PcdHeader& header) {
  PcdLayout layout;
  constexpr const char* kAxes[3] = {"x", "y", "z"};
  bool found[3] = {false, false, false};
  for (std::size_t f = 0; f < header.fields.size(); ++f) {
    const PcdField& field = header.fields[f];
    for (int axis = 0; axis < 3; ++axis) {
      if (field.name != kAxes[axis] || found[axis]) continue;
      found[axis] = true;
      layout.field[axis] = f;
      layout.byte_offset[axis] = layout.point_bytes;
      layout.value_offset[axis] = layout.point_values;
      if (field.type != 'F' || (field.size != 4 && field.size != 8) || field.count != 1) {
        fail(file, std::string("unsupported type for field '") + kAxes[axis] + "': " + field.type +
                       std::to_string(field.size) +
                       (field.count != 1 ? " COUNT " + std::to_string(field.count) : "") +
                       " (expected F4 or F8, COUNT 1)");
      }
    }
    layout.point_bytes += field.size * field.count;
    layout.point_values += field.count;
  }
  for (int axis = 0; axis < 3; ++axis) {
    if (!found[axis]) fail(file, std::string("missing field '") + kAxes[axis] + "' in FIELDS");
  }
  return layout;
}

std::string truncated_message(const PcdHeader& header, std::uint64_t at) {
  return "header says " + std::to_string(header.points) +
         " points but the file is truncated at point " + std::to_string(at);
}

// Bytes after the declared points: the header's count is too small (a reader that stopped there
// would silently drop data), or the file is not what it says.
[[noreturn]] void fail_left_over(const std::filesystem::path& file,
                                 const PcdHeader& header,
                                 std::uint64_t bytes) {
  fail(file, "header says " + std::to_string(header.points) + " points but " +
                 std::to_string(bytes) +
                 " bytes are left over after them (POINTS / WIDTH * HEIGHT is too small; "
                 "refusing to read part of the file)");
}

void read_binary(internal::FileReader& reader,
                 const PcdHeader& header,
                 const PcdLayout& layout,
                 PointCloudData& cloud) {
  const std::size_t stride = layout.point_bytes;
  const std::uint64_t remaining = reader.remaining();
  if (header.points > remaining / stride) {
    fail(reader.path(), truncated_message(header, remaining / stride));
  }
  const bool swap = !internal::host_is_little_endian();
  const bool all_float = header.fields[layout.field[0]].size == 4 &&
                         header.fields[layout.field[1]].size == 4 &&
                         header.fields[layout.field[2]].size == 4;
  const auto load = [&](const char* record, int axis) {
    const char* at = record + layout.byte_offset[axis];
    return header.fields[layout.field[axis]].size == 8
               ? internal::load_little_endian<double>(at, swap)
               : static_cast<double>(internal::load_little_endian<float>(at, swap));
  };
  cloud.points.reserve(static_cast<std::size_t>(header.points));
  // Blocks of whole records, one tight loop each.
  const std::size_t block = std::max<std::size_t>(stride, std::size_t{1} << 20);
  std::uint64_t done = 0;
  while (done < header.points) {
    std::size_t available = 0;
    const char* record = reader.peek(block, available);
    const auto n =
        static_cast<std::size_t>(std::min<std::uint64_t>(header.points - done, available / stride));
    if (n == 0) fail(reader.path(), truncated_message(header, done));
    if (all_float) {
      for (std::size_t i = 0; i < n; ++i, record += stride) {
        internal::add_point(
            cloud, internal::load_little_endian<float>(record + layout.byte_offset[0], swap),
            internal::load_little_endian<float>(record + layout.byte_offset[1], swap),
            internal::load_little_endian<float>(record + layout.byte_offset[2], swap));
      }
    } else {
      for (std::size_t i = 0; i < n; ++i, record += stride) {
        internal::add_point(cloud, load(record, 0), load(record, 1), load(record, 2));
      }
    }
    reader.consume(n * stride);
    done += n;
  }
  if (reader.remaining() > 0) fail_left_over(reader.path(), header, reader.remaining());
}

void read_ascii(internal::FileReader& reader,
                const PcdHeader& header,
                const PcdLayout& layout,
                PointCloudData& cloud) {
  const std::filesystem::path& file = reader.path();
  std::string_view line;
  std::vector<std::string_view> tokens;
  cloud.points.reserve(
      static_cast<std::size_t>(std::min<std::uint64_t>(header.points, reader.remaining() / 6)));
  for (std::uint64_t i = 0; i < header.points; ++i) {
    tokens.clear();
    while (tokens.empty()) {  // one point per line; blank lines skipped
      if (!reader.next_line(line)) fail(file, truncated_message(header, i));
      internal::split_blanks(line, tokens);
    }
    const auto at_line = [&] {
      return " at line " + std::to_string(reader.line_number());
    };
    if (tokens.size() != layout.point_values) {
      fail(file, "expected " + std::to_string(layout.point_values) + " values" + at_line() +
                     " (point " + std::to_string(i) + "), got " + std::to_string(tokens.size()));
    }
    double xyz[3] = {0.0, 0.0, 0.0};
    for (int axis = 0; axis < 3; ++axis) {
      const std::string_view token = tokens[layout.value_offset[axis]];
      if (!internal::parse_double(token, xyz[axis])) {
        fail(file, "non-numeric token " + internal::quote_token(token) + at_line());
      }
    }
    internal::add_point(cloud, xyz[0], xyz[1], xyz[2]);
  }
  // Only blank lines may follow the last point.
  const std::uint64_t end = reader.position();
  while (reader.next_line(line)) {
    internal::split_blanks(line, tokens);
    if (!tokens.empty()) fail_left_over(file, header, reader.size() - end);
  }
}

}  // namespace

PointCloudData read_pcd(const std::filesystem::path& file) {
  internal::FileReader reader(file);
  const PcdHeader header = parse_header(reader);
  const PcdLayout layout = find_layout(file, header);
  PointCloudData cloud;
  if (header.data == PcdData::kBinary) {
    read_binary(reader, header, layout, cloud);
  } else {
    read_ascii(reader, header, layout, cloud);
  }
  return cloud;
}

}  // namespace undergrowth::io
