// SPDX-License-Identifier: BSD-3-Clause
// PLY reader: ascii and binary_little_endian; the vertex element's x y z (float or double).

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

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

struct PlyTypeName {
  std::string_view name;
  PlyType type;
};

// Both the original names and the sized aliases of the PLY specification.
constexpr PlyTypeName kPlyTypeNames[] = {
    {"char", PlyType::kInt8},      {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
    {"uint8", PlyType::kUint8},    {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
    {"ushort", PlyType::kUint16},  {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
    {"int32", PlyType::kInt32},    {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
    {"float", PlyType::kFloat32},  {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
    {"float64", PlyType::kFloat64}};

std::optional<PlyType> parse_ply_type(std::string_view name) {
  for (const PlyTypeName& entry : kPlyTypeNames) {
    if (entry.name == name) return entry.type;
  }
  return std::nullopt;
}

std::size_t type_size(PlyType type) noexcept {
  switch (type) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 0;
}

bool is_integer(PlyType type) noexcept {
  return type != PlyType::kFloat32 && type != PlyType::kFloat64;
}

struct Property {
  std::string name;
  std::string type_name;  // as written in the header, for messages
  PlyType type = PlyType::kFloat32;
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;  // lists only
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> properties;
};

enum class PlyFormat { kAscii, kBinaryLittleEndian };

struct PlyHeader {
  PlyFormat format = PlyFormat::kAscii;
  std::vector<Element> elements;
};

// Reads the header lines up to and including end_header; the reader is left at the payload.
PlyHeader parse_header(internal::FileReader& reader) {
  const std::filesystem::path& file = reader.path();
  std::string_view line;
  std::vector<std::string_view> tokens;
  if (!reader.next_line(line, 4096)) fail(file, "empty file");
  internal::split_blanks(line, tokens);
  if (tokens.size() != 1 || tokens[0] != "ply") {
    fail(file, "bad magic: not a PLY file (the first line is not 'ply')");
  }
  PlyHeader header;
  bool have_format = false;
  while (reader.next_line(line, 65536)) {
    const std::string at = "bad header at line " + std::to_string(reader.line_number()) + ": ";
    internal::split_blanks(line, tokens);
    if (tokens.empty()) continue;
    const std::string_view keyword = tokens[0];
    if (keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "format") {
      if (tokens.size() != 3) fail(file, at + "expected 'format <type> <version>'");
      if (tokens[1] == "ascii") {
        header.format = PlyFormat::kAscii;
      } else if (tokens[1] == "binary_little_endian") {
        header.format = PlyFormat::kBinaryLittleEndian;
      } else if (tokens[1] == "binary_big_endian") {
        fail(file,
             "unsupported format binary_big_endian (convert to binary_little_endian or "
             "ascii)");
      } else {
        fail(file, at + "unknown format " + internal::quote_token(tokens[1]));
      }
      have_format = true;
    } else if (keyword == "element") {
      if (tokens.size() != 3) fail(file, at + "expected 'element <name> <count>'");
      Element element;
      element.name = std::string(tokens[1]);
      if (!internal::parse_count(tokens[2], element.count)) {
        fail(file, at + "element count " + internal::quote_token(tokens[2]) +
                       " is not a non-negative integer");
      }
      header.elements.push_back(std::move(element));
    } else if (keyword == "property") {
      if (header.elements.empty()) fail(file, at + "property before any element");
      Property property;
      if (tokens.size() == 5 && tokens[1] == "list") {
        const std::optional<PlyType> count_type = parse_ply_type(tokens[2]);
        const std::optional<PlyType> item_type = parse_ply_type(tokens[3]);
        if (!count_type || !item_type) {
          fail(file, at + "unknown property type " +
                         internal::quote_token(count_type ? tokens[3] : tokens[2]));
        }
        if (!is_integer(*count_type)) fail(file, at + "list count type must be an integer type");
        property.is_list = true;
        property.count_type = *count_type;
        property.type = *item_type;
        property.type_name = "list " + std::string(tokens[2]) + " " + std::string(tokens[3]);
        property.name = std::string(tokens[4]);
      } else if (tokens.size() == 3) {
        const std::optional<PlyType> type = parse_ply_type(tokens[1]);
        if (!type) fail(file, at + "unknown property type " + internal::quote_token(tokens[1]));
        property.type = *type;
        property.type_name = std::string(tokens[1]);
        property.name = std::string(tokens[2]);
      } else {
        fail(file, at + "expected 'property <type> <name>' or 'property list <count type> "
                        "<item type> <name>'");
      }
      header.elements.back().properties.push_back(std::move(property));
    } else if (keyword == "end_header") {
      if (!have_format) fail(file, "bad header: no 'format' line");
      return header;
    } else {
      fail(file, at + "unknown keyword " + internal::quote_token(keyword));
    }
  }
  fail(file, "bad header: no 'end_header' line");
}

// Where x, y and z live in the vertex element.
struct VertexLayout {
  std::size_t element = 0;  // index into PlyHeader::elements
  std::size_t property[3] = {0, 0, 0};
};

VertexLayout find_vertex_layout(const std::filesystem::path& file, const PlyHeader& header) {
  VertexLayout layout;
  bool found = false;
  for (std::size_t e = 0; e < header.elements.size(); ++e) {
    if (header.elements[e].name != "vertex") continue;
    if (found) fail(file, "bad header: more than one 'vertex' element");
    layout.element = e;
    found = true;
  }
  if (!found) fail(file, "no 'vertex' element in the header");
  const Element& vertex = header.elements[layout.element];
  constexpr const char* kAxes[3] = {"x", "y", "z"};
  for (int axis = 0; axis < 3; ++axis) {
    const auto it = std::find_if(vertex.properties.begin(), vertex.properties.end(),
                                 [&](const Property& p) { return p.name == kAxes[axis]; });
    if (it == vertex.properties.end()) {
      fail(file, std::string("missing vertex property '") + kAxes[axis] + "'");
    }
    if (it->is_list || is_integer(it->type)) {
      fail(file, std::string("unsupported type for vertex property '") + kAxes[axis] +
                     "': " + it->type_name + " (expected float or double)");
    }
    layout.property[axis] = static_cast<std::size_t>(it - vertex.properties.begin());
  }
  return layout;
}

std::string truncated_message(const Element& element, std::uint64_t at) {
  if (element.name == "vertex") {
    return "header says " + std::to_string(element.count) +
           " vertices but the file is truncated at vertex " + std::to_string(at);
  }
  return "header says " + std::to_string(element.count) + " '" + element.name +
         "' elements but the file is truncated at element " + std::to_string(at);
}

// "10 vertices" / "2 'face' elements", for messages.
std::string declared(const Element& element) {
  return std::to_string(element.count) +
         (element.name == "vertex" ? " vertices" : " '" + element.name + "' elements");
}

// Bytes after the last element the header declares: the header's counts are too small (a reader
// that stopped there would silently drop data), or the file is not what it says.
[[noreturn]] void fail_left_over(const std::filesystem::path& file,
                                 const PlyHeader& header,
                                 std::uint64_t bytes) {
  std::string counts;
  for (std::size_t e = 0; e < header.elements.size(); ++e) {
    counts += (e == 0                            ? ""
               : e + 1 == header.elements.size() ? " and "
                                                 : ", ") +
              declared(header.elements[e]);
  }
  fail(file, "header says " + counts + " but " + std::to_string(bytes) +
                 " bytes are left over after them (a count in the header is too small; "
                 "refusing to read part of the file)");
}

double load_real(const char* bytes, PlyType type, bool swap) noexcept {
  return type == PlyType::kFloat64 ? internal::load_little_endian<double>(bytes, swap)
                                   : internal::load_little_endian<float>(bytes, swap);
}

// A list count; false when negative.
bool load_count(const char* bytes, PlyType type, bool swap, std::uint64_t& count) noexcept {
  std::int64_t value = 0;
  switch (type) {
    case PlyType::kInt8:
      value = internal::load_little_endian<std::int8_t>(bytes, swap);
      break;
    case PlyType::kUint8:
      value = internal::load_little_endian<std::uint8_t>(bytes, swap);
      break;
    case PlyType::kInt16:
      value = internal::load_little_endian<std::int16_t>(bytes, swap);
      break;
    case PlyType::kUint16:
      value = internal::load_little_endian<std::uint16_t>(bytes, swap);
      break;
    case PlyType::kInt32:
      value = internal::load_little_endian<std::int32_t>(bytes, swap);
      break;
    case PlyType::kUint32:
      value = internal::load_little_endian<std::uint32_t>(bytes, swap);
      break;
    case PlyType::kFloat32:
    case PlyType::kFloat64:
      return false;
  }
  if (value < 0) return false;
  count = static_cast<std::uint64_t>(value);
  return true;
}

// Fixed-size records: a tight loop over blocks of whole records.
void read_fixed_vertices(internal::FileReader& reader,
                         const Element& element,
                         const VertexLayout& layout,
                         std::size_t stride,
                         const std::size_t (&offset)[3],
                         PointCloudData& cloud) {
  const bool swap = !internal::host_is_little_endian();
  const PlyType types[3] = {element.properties[layout.property[0]].type,
                            element.properties[layout.property[1]].type,
                            element.properties[layout.property[2]].type};
  const bool all_float = types[0] == PlyType::kFloat32 && types[1] == PlyType::kFloat32 &&
                         types[2] == PlyType::kFloat32;
  const std::size_t block = std::max<std::size_t>(stride, std::size_t{1} << 20);
  std::uint64_t done = 0;
  while (done < element.count) {
    std::size_t available = 0;
    const char* record = reader.peek(block, available);
    const auto n =
        static_cast<std::size_t>(std::min<std::uint64_t>(element.count - done, available / stride));
    if (n == 0) fail(reader.path(), truncated_message(element, done));
    if (all_float) {
      for (std::size_t i = 0; i < n; ++i, record += stride) {
        internal::add_point(cloud, internal::load_little_endian<float>(record + offset[0], swap),
                            internal::load_little_endian<float>(record + offset[1], swap),
                            internal::load_little_endian<float>(record + offset[2], swap));
      }
    } else {
      for (std::size_t i = 0; i < n; ++i, record += stride) {
        internal::add_point(cloud, load_real(record + offset[0], types[0], swap),
                            load_real(record + offset[1], types[1], swap),
                            load_real(record + offset[2], types[2], swap));
      }
    }
    reader.consume(n * stride);
    done += n;
  }
}

void read_binary(internal::FileReader& reader,
                 const PlyHeader& header,
                 const VertexLayout& layout,
                 PointCloudData& cloud) {
  const std::filesystem::path& file = reader.path();
  const bool swap = !internal::host_is_little_endian();
  for (std::size_t e = 0; e < header.elements.size(); ++e) {
    const Element& element = header.elements[e];
    const bool is_vertex = e == layout.element;
    const bool has_list = std::any_of(element.properties.begin(), element.properties.end(),
                                      [](const Property& p) { return p.is_list; });
    if (!has_list) {
      // Fixed-size records: one bounds check, then skip or read them in blocks.
      std::size_t stride = 0;
      std::size_t offset[3] = {0, 0, 0};
      for (std::size_t p = 0; p < element.properties.size(); ++p) {
        for (int axis = 0; axis < 3; ++axis) {
          if (is_vertex && layout.property[axis] == p) offset[axis] = stride;
        }
        stride += type_size(element.properties[p].type);
      }
      const std::uint64_t remaining = reader.remaining();
      if (stride > 0 && element.count > remaining / stride) {
        fail(file, truncated_message(element, remaining / stride));
      }
      if (is_vertex) {
        cloud.points.reserve(static_cast<std::size_t>(element.count));
        read_fixed_vertices(reader, element, layout, stride, offset, cloud);
      } else {
        reader.skip(element.count * stride);
      }
      continue;
    }
    // Variable-size records (list properties): walk each one.
    for (std::uint64_t i = 0; i < element.count; ++i) {
      double xyz[3] = {0.0, 0.0, 0.0};
      for (std::size_t p = 0; p < element.properties.size(); ++p) {
        const Property& property = element.properties[p];
        std::size_t available = 0;
        if (property.is_list) {
          const std::size_t count_size = type_size(property.count_type);
          const char* bytes = reader.peek(count_size, available);
          if (available < count_size) fail(file, truncated_message(element, i));
          std::uint64_t items = 0;
          if (!load_count(bytes, property.count_type, swap, items)) {
            fail(file, "negative list length in property '" + property.name + "' of '" +
                           element.name + "' element " + std::to_string(i));
          }
          reader.consume(count_size);
          const std::size_t item_size = type_size(property.type);
          if (items > reader.remaining() / item_size) fail(file, truncated_message(element, i));
          reader.skip(items * item_size);
        } else {
          const std::size_t size = type_size(property.type);
          const char* bytes = reader.peek(size, available);
          if (available < size) fail(file, truncated_message(element, i));
          if (is_vertex) {
            for (int axis = 0; axis < 3; ++axis) {
              if (layout.property[axis] == p) xyz[axis] = load_real(bytes, property.type, swap);
            }
          }
          reader.consume(size);
        }
      }
      if (is_vertex) internal::add_point(cloud, xyz[0], xyz[1], xyz[2]);
    }
  }
  if (reader.remaining() > 0) fail_left_over(file, header, reader.remaining());
}

void read_ascii(internal::FileReader& reader,
                const PlyHeader& header,
                const VertexLayout& layout,
                PointCloudData& cloud) {
  const std::filesystem::path& file = reader.path();
  std::string_view line;
  std::vector<std::string_view> tokens;
  for (std::size_t e = 0; e < header.elements.size(); ++e) {
    const Element& element = header.elements[e];
    const bool is_vertex = e == layout.element;
    if (is_vertex) {
      // At least "0 0 0\n" (6 bytes) per vertex: never reserve more than the file can hold.
      cloud.points.reserve(
          static_cast<std::size_t>(std::min<std::uint64_t>(element.count, reader.remaining() / 6)));
    }
    for (std::uint64_t i = 0; i < element.count; ++i) {
      // One instance per line; blank lines are skipped.
      tokens.clear();
      while (tokens.empty()) {
        if (!reader.next_line(line)) fail(file, truncated_message(element, i));
        internal::split_blanks(line, tokens);
      }
      const auto where = [&] {  // only built for a message
        return " at line " + std::to_string(reader.line_number()) + " ('" + element.name +
               "' element " + std::to_string(i) + ")";
      };
      std::size_t t = 0;
      double xyz[3] = {0.0, 0.0, 0.0};
      for (std::size_t p = 0; p < element.properties.size(); ++p) {
        const Property& property = element.properties[p];
        if (t >= tokens.size()) {
          fail(file, "too few values" + where() + ": expected at least " +
                         std::to_string(element.properties.size()) + ", got " +
                         std::to_string(tokens.size()));
        }
        if (property.is_list) {
          std::uint64_t items = 0;
          if (!internal::parse_count(tokens[t], items)) {
            fail(file, "bad list length " + internal::quote_token(tokens[t]) + where());
          }
          ++t;
          if (items > tokens.size() - t) {
            fail(file, "list '" + property.name + "' declares " + std::to_string(items) +
                           " items but the line has fewer" + where());
          }
          t += static_cast<std::size_t>(items);
          continue;
        }
        if (is_vertex) {
          for (int axis = 0; axis < 3; ++axis) {
            if (layout.property[axis] == p && !internal::parse_double(tokens[t], xyz[axis])) {
              fail(file, "non-numeric token " + internal::quote_token(tokens[t]) + where());
            }
          }
        }
        ++t;
      }
      if (t != tokens.size()) {
        fail(file, "too many values" + where() + ": expected " + std::to_string(t) + ", got " +
                       std::to_string(tokens.size()));
      }
      if (is_vertex) internal::add_point(cloud, xyz[0], xyz[1], xyz[2]);
    }
  }
  // Only blank lines may follow the last element.
  const std::uint64_t end = reader.position();
  while (reader.next_line(line)) {
    internal::split_blanks(line, tokens);
    if (!tokens.empty()) fail_left_over(file, header, reader.size() - end);
  }
}

}  // namespace

PointCloudData read_ply(const std::filesystem::path& file) {
  internal::FileReader reader(file);
  const PlyHeader header = parse_header(reader);
  const VertexLayout layout = find_vertex_layout(file, header);
  PointCloudData cloud;
  if (header.format == PlyFormat::kBinaryLittleEndian) {
    read_binary(reader, header, layout, cloud);
  } else {
    read_ascii(reader, header, layout, cloud);
  }
  return cloud;
}

}  // namespace undergrowth::io
