#include "host/export/little_endian.hpp"

#include <bit>

namespace gladius::export_detail {

namespace {

void append_bytes(std::string& out, std::uint64_t value, int bytes) {
  for (int i = 0; i < bytes; ++i) out.push_back(static_cast<char>((value >> (8 * i)) & 0xffu));
}

}  // namespace

void append_u16(std::string& out, std::uint16_t value) {
  append_bytes(out, value, 2);
}

void append_u32(std::string& out, std::uint32_t value) {
  append_bytes(out, value, 4);
}

void append_u64(std::string& out, std::uint64_t value) {
  append_bytes(out, value, 8);
}

void append_floats(std::string& out, const std::vector<float>& values) {
  out.reserve(out.size() + 4 * values.size());
  for (float v : values) append_u32(out, std::bit_cast<std::uint32_t>(v));
}

}  // namespace gladius::export_detail
