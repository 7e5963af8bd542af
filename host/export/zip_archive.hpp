// A zip archive of stored (uncompressed) members, as PKWARE's APPNOTE defines it: per member a
// local header and its bytes, then the central directory and its end record. No ZIP64, so at
// most 65,535 members and 4 GiB; numpy's npz is such an archive (docs/DESIGN.md section 7).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace gladius::export_detail {

// CRC-32 (ISO 3309, the polynomial zip and gzip use: reflected 0xEDB88320).
std::uint32_t crc32(std::string_view bytes);

class ZipArchive {
 public:
  // Throws std::invalid_argument for an empty or repeated name, or past the archive's limits.
  void add(const std::string& name, const std::string& bytes);
  // The whole archive. Members carry the DOS time 1980-01-01 00:00, so the bytes depend on the
  // content alone.
  std::string finish() const;

 private:
  struct Member {
    std::string name;
    std::uint32_t crc = 0;
    std::uint32_t size = 0;
    std::uint32_t offset = 0;
  };
  std::vector<Member> members_;
  std::string body_;  // the local headers and member bytes written so far
};

}  // namespace gladius::export_detail
