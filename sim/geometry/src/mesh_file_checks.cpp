#include "mesh_file_checks.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <set>
#include <vector>

#include "eti/common/error.hpp"

namespace eti::geometry {
namespace {
bool is_text(std::string_view line) {
  return std::all_of(line.begin(), line.end(), [](char c) { return c == '\t' || (c >= 0x20 && c <= 0x7e); });
}

// An element count: every row takes at least a byte of the file, so no count is larger than the file.
bool is_count(std::string_view word, std::size_t file_size) {
  if (word.empty() || word.size() > 10 || word.find_first_not_of("0123456789") != std::string_view::npos) return false;
  return std::stoull(std::string(word)) <= file_size;
}

bool is_ply_type(std::string_view word) {
  static constexpr std::array<std::string_view, 16> kTypes = {"char",  "uchar",  "short",   "ushort", "int",   "uint",
                                                              "float", "double", "int8",    "uint8",  "int16", "uint16",
                                                              "int32", "uint32", "float32", "float64"};
  return std::find(kTypes.begin(), kTypes.end(), word) != kTypes.end();
}

std::vector<std::string_view> split_words(std::string_view line) {
  std::vector<std::string_view> words;
  for (std::size_t at = line.find_first_not_of(" \t"); at != std::string_view::npos;
       at = line.find_first_not_of(" \t", at)) {
    const std::size_t end = std::min(line.find_first_of(" \t", at), line.size());
    words.push_back(line.substr(at, end - at));
    at = end;
  }
  return words;
}

std::size_t ply_type_size(std::string_view type) {
  if (type == "char" || type == "uchar" || type == "int8" || type == "uint8") return 1;
  if (type == "short" || type == "ushort" || type == "int16" || type == "uint16") return 2;
  if (type == "double" || type == "float64") return 8;
  return 4;
}

bool is_ply_integer_type(std::string_view type) {
  return type != "float" && type != "float32" && type != "double" && type != "float64";
}

// The largest list count of a type: Assimp 5.2 reads a signed count as signed and allocates for what it becomes as
// an unsigned number, so a signed type's counts stop below its sign bit.
unsigned long long ply_count_maximum(std::string_view type) {
  const bool is_signed =
      type == "char" || type == "int8" || type == "short" || type == "int16" || type == "int" || type == "int32";
  return (1ULL << (8 * ply_type_size(type) - (is_signed ? 1 : 0))) - 1;
}

struct PlyProperty {
  std::string_view count_type;  // empty: a scalar
  std::string_view value_type;
  bool vertex_index = false;  // a face's corner list: each value indexes the vertex element
};

struct PlyElement {
  std::string_view name;
  std::size_t count = 0;
  std::vector<PlyProperty> properties;
};

// A PLY header's lines after "ply": one format line, then elements, each with its uniquely named properties.
class PlyHeaderCheck {
 public:
  PlyHeaderCheck(std::string_view origin, std::size_t file_size) : origin_(origin), file_size_(file_size) {}

  const std::vector<PlyElement>& layout() const { return layout_; }
  std::string_view format() const { return format_name_; }

  void line(std::size_t number, std::string_view text) {
    number_ = number;
    if (!is_text(text)) fail("holds bytes that are not text");
    const std::vector<std::string_view> words = split_words(text);
    const std::string_view keyword = words.empty() ? std::string_view() : words[0];
    if (keyword == "comment" || keyword == "obj_info") return;
    if (keyword == "format") return format(words);
    if (!format_) fail("comes before the format line");
    if (keyword == "element") return element(words);
    if (keyword == "property") return property(words);
    fail("is not a format, element, property or comment line");
  }

 private:
  [[noreturn]] void fail(std::string_view what) const {
    throw Error(fmt::format("{}: not a readable ply mesh (PLY header line {} {})", origin_, number_, what));
  }
  void format(const std::vector<std::string_view>& words) {
    if (format_) fail("is a second format line");
    if (words.size() != 3 ||
        (words[1] != "ascii" && words[1] != "binary_little_endian" && words[1] != "binary_big_endian"))
      fail("is not 'format ascii|binary_little_endian|binary_big_endian VERSION'");
    format_ = true;
    format_name_ = words[1];
  }
  void element(const std::vector<std::string_view>& words) {
    if (words.size() != 3 || !is_count(words[2], file_size_))
      fail("is not 'element NAME COUNT' (a count up to the file size)");
    if (!elements_.emplace(words[1]).second) fail(fmt::format("declares the element '{}' twice", words[1]));
    properties_.clear();
    layout_.push_back({words[1], std::stoull(std::string(words[2])), {}});
  }
  void property(const std::vector<std::string_view>& words) {
    if (elements_.empty()) fail("is a property before any element");
    const bool scalar = words.size() == 3 && is_ply_type(words[1]);
    const bool list = words.size() == 5 && words[1] == "list" && is_ply_type(words[2]) &&
                      is_ply_integer_type(words[2]) && is_ply_type(words[3]);
    if (!scalar && !list) fail("is not 'property TYPE NAME' or 'property list INTEGER_TYPE TYPE NAME'");
    if (!properties_.emplace(words.back()).second) fail(fmt::format("declares the property '{}' twice", words.back()));
    const bool corners =
        layout_.back().name == "face" && (words.back() == "vertex_indices" || words.back() == "vertex_index");
    layout_.back().properties.push_back(list ? PlyProperty{words[2], words[3], corners} : PlyProperty{{}, words[1]});
  }

  std::string_view origin_;
  std::size_t file_size_;
  std::size_t number_ = 0;
  bool format_ = false;
  std::string_view format_name_;
  std::set<std::string, std::less<>> elements_, properties_;
  std::vector<PlyElement> layout_;
};

// The vertex element's row count; a surface mesh has one (Assimp 5.2 allocates for the largest corner index when
// it finds none: 34 GB).
std::size_t vertex_count(const std::vector<PlyElement>& layout, std::string_view origin) {
  for (const PlyElement& element : layout)
    if (element.name == "vertex") return element.count;
  throw Error(fmt::format("{}: not a readable ply mesh (the PLY header declares no vertex element)", origin));
}

bool is_integer(std::string_view word) {
  long long value = 0;
  const auto [end, error] = std::from_chars(word.data(), word.data() + word.size(), value);
  return !word.empty() && error == std::errc() && end == word.data() + word.size();
}

bool is_finite_number(std::string_view word) {
  if (word.starts_with('+')) word.remove_prefix(1);
  double value = 0;
  const auto [end, error] = std::from_chars(word.data(), word.data() + word.size(), value);
  return !word.empty() && error == std::errc() && end == word.data() + word.size() && std::isfinite(value);
}

// An ASCII body: one line per row holding exactly its properties' values, every list count within its type and
// the values that follow it (Assimp 5.2 allocates what a count says, 30 GB for a long digit string).
void check_ply_ascii_body(const std::vector<PlyElement>& layout, std::string_view body, std::size_t first_line,
                          std::string_view origin) {
  const std::size_t vertices = vertex_count(layout, origin);
  std::size_t start = 0, number = first_line;
  const auto next_line = [&]() -> std::vector<std::string_view> {
    while (start < body.size()) {
      const std::size_t stop = std::min(body.find('\n', start), body.size());
      const std::vector<std::string_view> words = split_words(body.substr(start, stop - start));
      start = stop + 1;
      ++number;
      if (!words.empty() && !(words.size() == 1 && words[0] == "\r")) return words;
    }
    throw Error(fmt::format("{}: not a readable ply mesh (the PLY body ends before its last element's rows)", origin));
  };
  for (const PlyElement& element : layout)
    for (std::size_t row = 0; row < element.count; ++row) {
      std::vector<std::string_view> words = next_line();
      if (!words.empty() && words.back().ends_with('\r')) words.back().remove_suffix(1);
      const auto fail = [&](std::string_view what) {
        throw Error(fmt::format("{}: not a readable ply mesh (PLY line {}, element '{}' row {}, {})", origin, number,
                                element.name, row, what));
      };
      std::size_t at = 0;
      const auto value = [&](std::string_view type) {
        if (at >= words.size()) fail("has too few values");
        const std::string_view word = words[at++];
        if (!(is_ply_integer_type(type) ? is_integer(word) : is_finite_number(word)))
          fail(fmt::format("holds '{}', not a {} value", word, type));
        return word;
      };
      for (const PlyProperty& property : element.properties) {
        if (property.count_type.empty()) {
          value(property.value_type);
          continue;
        }
        const std::string_view count = value(property.count_type);
        const unsigned long long maximum = ply_count_maximum(property.count_type);
        if (count.starts_with('-') ||
            std::stoull(std::string(count)) > std::min<unsigned long long>(maximum, words.size() - at))
          fail(fmt::format("has the list count {}, more than its values", count));
        for (unsigned long long i = std::stoull(std::string(count)); i > 0; --i) {
          const std::string_view index = value(property.value_type);
          if (property.vertex_index && (index.starts_with('-') || std::stoull(std::string(index)) >= vertices))
            fail(fmt::format("has the corner {}, not one of the {} vertices", index, vertices));
        }
      }
      if (at != words.size()) fail("has more values than its element's properties");
    }
}

// A binary body: every list count within its type and within the file.
void check_ply_binary_body(const std::vector<PlyElement>& layout, std::string_view body, bool big_endian,
                           std::string_view origin) {
  const std::size_t vertices = vertex_count(layout, origin);
  std::size_t at = 0;
  const auto read = [&](std::size_t size) {  // an unsigned number of `size` bytes at `at`
    unsigned long long number = 0;
    for (std::size_t i = 0; i < size; ++i)
      number = (number << 8) | static_cast<unsigned char>(body[at + (big_endian ? i : size - 1 - i)]);
    at += size;
    return number;
  };
  for (const PlyElement& element : layout)
    for (std::size_t row = 0; row < element.count; ++row)
      for (const PlyProperty& property : element.properties) {
        const auto fail = [&](std::string_view what) {
          throw Error(
              fmt::format("{}: not a readable ply mesh (PLY element '{}' row {} {})", origin, element.name, row, what));
        };
        const std::size_t value_size = ply_type_size(property.value_type);
        if (property.count_type.empty()) {
          if (body.size() - at < value_size) fail("runs past the end of the file");
          at += value_size;
          continue;
        }
        const std::size_t count_size = ply_type_size(property.count_type);
        if (body.size() - at < count_size) fail("runs past the end of the file");
        const unsigned long long count = read(count_size);
        if (count > ply_count_maximum(property.count_type))
          fail(fmt::format("has the list count {}, negative as a {}", count, property.count_type));
        if (count > (body.size() - at) / value_size)
          fail(fmt::format("has the list count {}, past the end of the file", count));
        if (!property.vertex_index) {
          at += count * value_size;
          continue;
        }
        for (unsigned long long i = 0; i < count; ++i) {
          const unsigned long long index = read(value_size);  // a negative one is above any vertex count
          if (index >= vertices || index > ply_count_maximum(property.value_type))
            fail(fmt::format("has the corner {}, not one of the {} vertices", index, vertices));
        }
      }
}

}  // namespace

// Assimp 5.2's PLY reader loops without end on some malformed header lines (bytes that are not text), reads for as
// many rows as a count says, and writes past its buffers when an element is declared twice.
void check_ply_header(std::string_view bytes, std::string_view origin) {
  std::size_t end = bytes.find("\nend_header");
  const auto header_ends_at = [&](std::size_t at) {
    const std::string_view rest = bytes.substr(at + 11);
    return rest.starts_with("\n") || rest.starts_with("\r\n");
  };
  while (end != std::string_view::npos && !header_ends_at(end)) end = bytes.find("\nend_header", end + 1);
  if (end == std::string_view::npos)
    throw Error(fmt::format("{}: not a readable ply mesh (no end_header line)", origin));
  PlyHeaderCheck check(origin, bytes.size());
  std::size_t start = 0, number = 1;
  for (; start <= end; ++number) {
    const std::size_t stop = bytes.find('\n', start);
    std::string_view line = bytes.substr(start, stop - start);
    start = stop + 1;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (number == 1 && line != "ply") throw Error(fmt::format("{}: not a readable ply mesh (no 'ply' line)", origin));
    if (number > 1) check.line(number, line);
  }
  const std::size_t body = bytes.find('\n', end + 1) + 1;  // after the end_header line
  if (check.format() == "ascii")
    check_ply_ascii_body(check.layout(), bytes.substr(body), number, origin);
  else
    check_ply_binary_body(check.layout(), bytes.substr(body), check.format() == "binary_big_endian", origin);
}

namespace {
// A 1-based index into `count` items given so far, or a negative one counted back from the last.
bool is_index(std::string_view word, std::size_t count) {
  long long value = 0;
  const auto [end, error] = std::from_chars(word.data(), word.data() + word.size(), value);
  if (word.empty() || error != std::errc() || end != word.data() + word.size() || value == 0) return false;
  return static_cast<unsigned long long>(value > 0 ? value : -value) <= count;
}

// One OBJ file, statement by statement: what Assimp's parser is given is well formed.
class ObjCheck {
 public:
  explicit ObjCheck(std::string_view origin) : origin_(origin) {}

  // False for a line to leave out (a material library).
  bool line(std::size_t number, std::string_view text) {
    number_ = number;
    if (!is_text(text)) fail("holds bytes that are not text");
    const std::vector<std::string_view> words = split_words(text);
    if (words.empty() || words[0].starts_with('#')) return true;
    const std::string_view keyword = words[0];
    if (keyword == "mtllib") return false;
    if (keyword == "o" || keyword == "g" || keyword == "s" || keyword == "usemtl") return true;
    if (keyword == "v")
      numbers(words, 3, 6, vertices_);
    else if (keyword == "vn")
      numbers(words, 3, 3, normals_);
    else if (keyword == "vt")
      numbers(words, 1, 3, texture_coordinates_);
    else if (keyword == "f" || keyword == "l" || keyword == "p")
      corners(words, keyword == "f" ? 3 : keyword == "l" ? 2 : 1);
    else
      fail(fmt::format("is not a v, vn, vt, f, l, p, o, g, s, usemtl or mtllib statement ('{}')", keyword));
    return true;
  }

 private:
  [[noreturn]] void fail(std::string_view what) const {
    throw Error(fmt::format("{}: not a readable obj mesh (OBJ line {} {})", origin_, number_, what));
  }
  void numbers(const std::vector<std::string_view>& words, std::size_t low, std::size_t high, std::size_t& count) {
    if (words.size() < low + 1 || words.size() > high + 1 ||
        !std::all_of(words.begin() + 1, words.end(), is_finite_number))
      fail(fmt::format("should give {} to {} finite numbers after '{}'", low, high, words[0]));
    ++count;
  }
  // v, v/vt, v//vn or v/vt/vn, each an index of what was given before.
  bool corner(std::string_view token) const {
    const std::size_t first = token.find('/');
    if (first == std::string_view::npos) return is_index(token, vertices_);
    const std::size_t second = token.find('/', first + 1);
    const std::string_view texture =
        token.substr(first + 1, second == std::string_view::npos ? second : second - first - 1);
    if (!is_index(token.substr(0, first), vertices_)) return false;
    if (second == std::string_view::npos) return is_index(texture, texture_coordinates_);
    return (texture.empty() || is_index(texture, texture_coordinates_)) && is_index(token.substr(second + 1), normals_);
  }
  void corners(const std::vector<std::string_view>& words, std::size_t minimum) {
    if (words.size() < minimum + 1) fail(fmt::format("should give at least {} corners after '{}'", minimum, words[0]));
    for (std::size_t i = 1; i < words.size(); ++i)
      if (!corner(words[i]))
        fail(fmt::format("has the corner '{}', not an index of a vertex (texture coordinate, normal) given before",
                         words[i]));
  }

  std::string_view origin_;
  std::size_t number_ = 0, vertices_ = 0, normals_ = 0, texture_coordinates_ = 0;
};
}  // namespace

// Assimp 5.2's OBJ parser reads out of bounds on malformed statements (bytes that are not text, indices of vertices
// not given).
std::string checked_obj_text(std::string_view bytes, std::string_view origin) {
  std::string text(bytes);
  ObjCheck check(origin);
  std::size_t start = 0;
  for (std::size_t number = 1; start < text.size(); ++number) {
    const std::size_t stop = std::min(text.find('\n', start), text.size());
    std::string_view line = std::string_view(text).substr(start, stop - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (!check.line(number, line)) std::fill(text.begin() + start, text.begin() + stop, ' ');
    start = stop + 1;
  }
  return text;
}
}  // namespace eti::geometry
