#pragma once
// Little-endian byte writing and bounds-checked reading for the snapshot formats (private to the recorder).
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <bit>
#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <span>
#include <string_view>
#include <vector>

#include "eti/common/error.hpp"
#include "eti/geometry/pose.hpp"

namespace eti::recorder {
static_assert(std::endian::native == std::endian::little, "the snapshot formats are little-endian; add byte swapping");

class ByteWriter {
 public:
  template <class T>
  void put(T value) {
    const auto* bytes = reinterpret_cast<const std::uint8_t*>(&value);
    out.insert(out.end(), bytes, bytes + sizeof(T));
  }
  void put_bytes(std::span<const std::uint8_t> bytes) { out.insert(out.end(), bytes.begin(), bytes.end()); }
  void put_doubles(std::initializer_list<double> values) {
    for (double v : values) put(v);
  }
  void put_vector(const Eigen::Vector3d& v) { put_doubles({v.x(), v.y(), v.z()}); }
  void put_vectors(const std::vector<Eigen::Vector3d>& values) {
    put<std::uint64_t>(values.size());
    for (const auto& v : values) put_vector(v);
  }
  /// Vectors as the bit patterns of their coordinates XOR those of `reference` (same count): values close to the
  /// reference share their sign, exponent and leading mantissa bits, so the bytes are mostly zero and deflate packs
  /// them several times tighter than the values; exact both ways.
  void put_xor_vectors(const std::vector<Eigen::Vector3d>& values, const std::vector<Eigen::Vector3d>& reference) {
    put<std::uint64_t>(values.size());
    for (std::size_t i = 0; i < values.size(); ++i)
      for (int k = 0; k < 3; ++k)
        put(std::bit_cast<std::uint64_t>(values[i][k]) ^ std::bit_cast<std::uint64_t>(reference[i][k]));
  }
  void put_quaternion(const Eigen::Quaterniond& q) { put_doubles({q.w(), q.x(), q.y(), q.z()}); }
  void put_pose(const geometry::Pose& pose) {
    put_vector(pose.position);
    put_quaternion(pose.orientation);
  }
  void put_list(const std::vector<double>& values) {
    put<std::uint64_t>(values.size());
    for (double v : values) put(v);
  }
  /// Lists of lists (a frame's probes): the outer count, then each list as put_list.
  void put_lists(const std::vector<std::vector<double>>& lists) {
    put<std::uint64_t>(lists.size());
    for (const auto& values : lists) put_list(values);
  }
  std::vector<std::uint8_t> out;
};

class ByteReader {
 public:
  /// `format` names the bytes in errors ("eti-state-2 snapshot ...").
  ByteReader(std::span<const std::uint8_t> bytes, std::string_view format) : bytes_(bytes), format_(format) {}
  template <class T>
  T get() {
    if (bytes_.size() - offset_ < sizeof(T))
      throw Error(fmt::format("{} snapshot is truncated at byte {} of {}", format_, offset_, bytes_.size()));
    T value;
    std::memcpy(&value, bytes_.data() + offset_, sizeof(T));
    offset_ += sizeof(T);
    return value;
  }
  std::span<const std::uint8_t> get_bytes(std::uint64_t size) {
    if (bytes_.size() - offset_ < size)
      throw Error(fmt::format("{} snapshot is truncated at byte {} of {}", format_, offset_, bytes_.size()));
    const auto part = bytes_.subspan(offset_, static_cast<std::size_t>(size));
    offset_ += static_cast<std::size_t>(size);
    return part;
  }
  bool get_flag() { return get<std::uint8_t>() != 0; }
  std::uint64_t count(std::uint64_t expected, const char* what) {
    const auto n = get<std::uint64_t>();
    if (n != expected) throw Error(fmt::format("{} snapshot has {} {}, the model {}", format_, n, what, expected));
    return n;
  }
  /// A length prefix no larger than what the remaining bytes could hold at `element_bytes` each.
  std::uint64_t bounded_count(std::size_t element_bytes, const char* what) {
    const auto n = get<std::uint64_t>();
    if (element_bytes > 0 && n > (bytes_.size() - offset_) / element_bytes)
      throw Error(fmt::format("{} snapshot is truncated in its {}", format_, what));
    return n;
  }
  Eigen::Vector3d vector() {
    const double x = get<double>(), y = get<double>(), z = get<double>();
    return {x, y, z};
  }
  /// put_xor_vectors() values: as many as `reference` holds (checked against the count).
  std::vector<Eigen::Vector3d> xor_vectors(const std::vector<Eigen::Vector3d>& reference, const char* what) {
    std::vector<Eigen::Vector3d> values(count(reference.size(), what));
    for (std::size_t i = 0; i < values.size(); ++i)
      for (int k = 0; k < 3; ++k)
        values[i][k] = std::bit_cast<double>(get<std::uint64_t>() ^ std::bit_cast<std::uint64_t>(reference[i][k]));
    return values;
  }
  Eigen::Quaterniond quaternion() {
    const double w = get<double>(), x = get<double>(), y = get<double>(), z = get<double>();
    return Eigen::Quaterniond(w, x, y, z);
  }
  geometry::Pose pose() {
    geometry::Pose pose;
    pose.position = vector();
    pose.orientation = quaternion();
    return pose;
  }
  void list(std::vector<double>& values, std::uint64_t expected, const char* what) {
    values.resize(count(expected, what));
    for (double& v : values) v = get<double>();
  }
  std::vector<std::vector<double>> lists() {
    std::vector<std::vector<double>> lists(bounded_count(sizeof(std::uint64_t), "lists"));
    for (auto& values : lists) {
      values.resize(bounded_count(sizeof(double), "list"));
      for (double& v : values) v = get<double>();
    }
    return lists;
  }
  bool at_end() const { return offset_ == bytes_.size(); }
  std::span<const std::uint8_t> rest() const { return bytes_.subspan(offset_); }

 private:
  std::span<const std::uint8_t> bytes_;
  std::string_view format_;
  std::size_t offset_ = 0;
};
}  // namespace eti::recorder
