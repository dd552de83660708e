// The superblock's "open for writing" mark of a file a killed writer left (what HDF5's h5clear -s clears), so that
// `eti log recover` can read a copy of it. Superblock versions 2 and 3 carry the mark and a Jenkins lookup3
// checksum (HDF5's metadata checksum) over the fields before it.
#include <fmt/format.h>

#include <array>
#include <cstdint>
#include <fstream>

#include "eti/common/error.hpp"
#include "eti/common/h5.hpp"

namespace eti::h5 {
namespace fs = std::filesystem;
namespace {
constexpr std::size_t kFlagsAt = 11;

std::uint32_t rotate(std::uint32_t x, int k) { return (x << k) | (x >> (32 - k)); }

void mix(std::uint32_t& a, std::uint32_t& b, std::uint32_t& c) {
  a -= c, a ^= rotate(c, 4), c += b;
  b -= a, b ^= rotate(a, 6), a += c;
  c -= b, c ^= rotate(b, 8), b += a;
  a -= c, a ^= rotate(c, 16), c += b;
  b -= a, b ^= rotate(a, 19), a += c;
  c -= b, c ^= rotate(b, 4), b += a;
}

void final_mix(std::uint32_t& a, std::uint32_t& b, std::uint32_t& c) {
  c ^= b, c -= rotate(b, 14);
  a ^= c, a -= rotate(c, 11);
  b ^= a, b -= rotate(a, 25);
  c ^= b, c -= rotate(b, 16);
  a ^= c, a -= rotate(c, 4);
  b ^= a, b -= rotate(a, 14);
  c ^= b, c -= rotate(b, 24);
}

std::uint32_t word(const unsigned char* k, std::size_t count) {
  std::uint32_t value = 0;
  for (std::size_t i = 0; i < count; ++i) value |= static_cast<std::uint32_t>(k[i]) << (8 * i);
  return value;
}

// Bob Jenkins' lookup3 hashlittle, byte by byte, with initial value 0: HDF5's H5_checksum_metadata.
std::uint32_t lookup3(const unsigned char* k, std::size_t length) {
  std::uint32_t a = 0xdeadbeef + static_cast<std::uint32_t>(length);
  std::uint32_t b = a, c = a;
  for (; length > 12; length -= 12, k += 12) {
    a += word(k, 4), b += word(k + 4, 4), c += word(k + 8, 4);
    mix(a, b, c);
  }
  if (length == 0) return c;
  a += word(k, std::min<std::size_t>(length, 4));
  if (length > 4) b += word(k + 4, std::min<std::size_t>(length - 4, 4));
  if (length > 8) c += word(k + 8, length - 8);
  final_mix(a, b, c);
  return c;
}

struct SuperblockBytes {
  std::array<unsigned char, 64> bytes{};
  std::size_t checksum_at = 0;  // 0: a version without the mark
};

SuperblockBytes read_modern_superblock(const fs::path& path) {
  SuperblockBytes sb;
  std::ifstream in(path, std::ios::binary);
  in.read(reinterpret_cast<char*>(sb.bytes.data()), sb.bytes.size());
  const int version = sb.bytes[8], offset_bytes = sb.bytes[9];
  if (in.gcount() < 48 || version < 2 || version > 3 || (offset_bytes != 4 && offset_bytes != 8)) return sb;
  sb.checksum_at = 12 + 4 * static_cast<std::size_t>(offset_bytes);
  return sb;
}
}  // namespace

bool marked_open_for_writing(const fs::path& path) {
  const SuperblockBytes sb = read_modern_superblock(path);
  return sb.checksum_at > 0 && sb.bytes[kFlagsAt] != 0;
}

void clear_open_for_writing_mark(const fs::path& path) {
  SuperblockBytes sb = read_modern_superblock(path);
  if (sb.checksum_at == 0) throw Error(fmt::format("{}: not a superblock that carries a writing mark", path.string()));
  const std::uint32_t stored = word(sb.bytes.data() + sb.checksum_at, 4);
  if (lookup3(sb.bytes.data(), sb.checksum_at) != stored)
    throw Error(fmt::format("{}: unreadable HDF5 (its superblock checksum does not match)", path.string()));
  sb.bytes[kFlagsAt] = 0;
  const std::uint32_t checksum = lookup3(sb.bytes.data(), sb.checksum_at);
  for (int i = 0; i < 4; ++i) sb.bytes[sb.checksum_at + i] = static_cast<unsigned char>(checksum >> (8 * i));
  std::fstream out(path, std::ios::binary | std::ios::in | std::ios::out);
  out.write(reinterpret_cast<const char*>(sb.bytes.data()), static_cast<std::streamsize>(sb.checksum_at + 4));
  if (!out) throw Error(fmt::format("cannot write {}", path.string()));
}
}  // namespace eti::h5
