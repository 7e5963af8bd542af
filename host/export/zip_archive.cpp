#include "host/export/zip_archive.hpp"

#include <array>
#include <limits>
#include <stdexcept>

#include "host/export/little_endian.hpp"

namespace gladius::export_detail {
namespace {

constexpr std::uint32_t kLocalHeader = 0x04034b50;
constexpr std::uint32_t kCentralHeader = 0x02014b50;
constexpr std::uint32_t kEndOfCentralDirectory = 0x06054b50;
constexpr std::uint16_t kVersion = 20;  // 2.0: what a stored member needs, as Python writes it
constexpr std::uint16_t kStored = 0;
constexpr std::uint16_t kDosTime = 0;                        // 00:00:00
constexpr std::uint16_t kDosDate = (0 << 9) | (1 << 5) | 1;  // 1980-01-01
constexpr std::uint64_t kMaxU32 = std::numeric_limits<std::uint32_t>::max();

std::array<std::uint32_t, 256> crc_table() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}

}  // namespace

std::uint32_t crc32(std::string_view bytes) {
  static const std::array<std::uint32_t, 256> table = crc_table();
  std::uint32_t c = 0xFFFFFFFFu;
  for (char ch : bytes) c = table[(c ^ static_cast<unsigned char>(ch)) & 0xffu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

void ZipArchive::add(const std::string& name, const std::string& bytes) {
  if (name.empty() || name.size() > 0xffff) {
    throw std::invalid_argument("zip: a member name must have 1 to 65535 bytes");
  }
  for (const Member& m : members_) {
    if (m.name == name) throw std::invalid_argument("zip: member " + name + " is there twice");
  }
  if (members_.size() >= 0xffff) throw std::invalid_argument("zip: more than 65535 members");
  const std::uint64_t header = 30 + name.size();
  if (body_.size() + header + bytes.size() > kMaxU32) {
    throw std::invalid_argument("zip: the archive would exceed 4 GiB, which needs ZIP64");
  }
  Member m{name, crc32(bytes), static_cast<std::uint32_t>(bytes.size()),
           static_cast<std::uint32_t>(body_.size())};
  append_u32(body_, kLocalHeader);
  append_u16(body_, kVersion);
  append_u16(body_, 0);  // flags: sizes in the header, ASCII name
  append_u16(body_, kStored);
  append_u16(body_, kDosTime);
  append_u16(body_, kDosDate);
  append_u32(body_, m.crc);
  append_u32(body_, m.size);  // compressed size: stored, the same
  append_u32(body_, m.size);
  append_u16(body_, static_cast<std::uint16_t>(name.size()));
  append_u16(body_, 0);  // no extra field
  body_ += name;
  body_ += bytes;
  members_.push_back(std::move(m));
}

std::string ZipArchive::finish() const {
  std::string directory;
  for (const Member& m : members_) {
    append_u32(directory, kCentralHeader);
    append_u16(directory, kVersion);  // made by: MS-DOS attributes, version 2.0
    append_u16(directory, kVersion);
    append_u16(directory, 0);
    append_u16(directory, kStored);
    append_u16(directory, kDosTime);
    append_u16(directory, kDosDate);
    append_u32(directory, m.crc);
    append_u32(directory, m.size);
    append_u32(directory, m.size);
    append_u16(directory, static_cast<std::uint16_t>(m.name.size()));
    append_u16(directory, 0);  // extra field
    append_u16(directory, 0);  // comment
    append_u16(directory, 0);  // disk number
    append_u16(directory, 0);  // internal attributes
    append_u32(directory, 0);  // external attributes
    append_u32(directory, m.offset);
    directory += m.name;
  }
  if (body_.size() + directory.size() > kMaxU32) {
    throw std::invalid_argument("zip: the archive would exceed 4 GiB, which needs ZIP64");
  }
  std::string out = body_ + directory;
  append_u32(out, kEndOfCentralDirectory);
  append_u16(out, 0);  // this disk
  append_u16(out, 0);  // the directory's disk
  append_u16(out, static_cast<std::uint16_t>(members_.size()));
  append_u16(out, static_cast<std::uint16_t>(members_.size()));
  append_u32(out, static_cast<std::uint32_t>(directory.size()));
  append_u32(out, static_cast<std::uint32_t>(body_.size()));
  append_u16(out, 0);  // no comment
  return out;
}

}  // namespace gladius::export_detail
