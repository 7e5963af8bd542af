// The entry points of the HDF5 pre-checks (hdf5_object_header_check.hpp): each reads the file
// through FileBytes and turns a Refusal into the message it returns.
#include "host/data/hdf5_object_header_check.hpp"

#include <algorithm>
#include <cstring>
#include <utility>

#include "host/data/hdf5_bytes.hpp"
#include "host/data/hdf5_format.hpp"
#include "host/data/hdf5_group_symbol_table.hpp"
#include "host/data/hdf5_object_header_walk.hpp"

namespace gladius::data_detail {
namespace {

// Addresses and lengths are read into 64 bits.
void check_field_sizes(const Hdf5Addressing& at) {
  for (const auto& [bytes, name] :
       {std::pair{at.address_bytes, "addresses"}, std::pair{at.length_bytes, "lengths"}}) {
    if (bytes < 2 || bytes > 8) {
      damaged("its superblock declares " + str(bytes) + "-byte " + name +
              "; HDF5 files use 2 to 8");
    }
  }
}

}  // namespace

std::string find_root_object_header(const std::filesystem::path& file, const Hdf5Addressing& at,
                                    std::uint64_t& address) {
  const std::string what = "its superblock (at byte " + str(at.base) + ")";
  try {
    check_field_sizes(at);
    FileBytes bytes(file, at);
    if (at.base >= at.file_bytes) damaged(what + " lies past the file's end");
    const Bytes s = bytes.read(at.base, std::min<std::uint64_t>(96, at.file_bytes - at.base), what);
    if (s.size() < 16 || std::memcmp(s.data(), kSuperblockSignature.data(), 8) != 0) {
      damaged(what + " lacks the HDF5 signature");
    }
    const unsigned version = s[8];
    std::size_t stored_address_bytes = 0, stored_length_bytes = 0, root_at = 0;
    if (version <= 1) {
      stored_address_bytes = s[13];
      stored_length_bytes = s[14];
      // The fixed fields, four addresses (base, free space, end of file, driver information),
      // then the root group's symbol table entry: its name's offset, its object header.
      root_at = (version == 0 ? 24 : 28) + 5 * at.address_bytes;
    } else if (version <= 3) {
      stored_address_bytes = s[9];
      stored_length_bytes = s[10];
      root_at = 12 + 3 * at.address_bytes;  // after base, extension and end-of-file addresses
    } else {
      unsupported(what + " has version " + str(version) + ", which HDF5 1.10 does not read");
    }
    if (stored_address_bytes != at.address_bytes || stored_length_bytes != at.length_bytes) {
      damaged(what + " records " + str(stored_address_bytes) + "-byte addresses and " +
              str(stored_length_bytes) + "-byte lengths, not the " + str(at.address_bytes) +
              " and " + str(at.length_bytes) + " HDF5 read");
    }
    Fields f(s.data(), s.size(), what);
    f.skip(root_at);
    address = f.take(at.address_bytes);
    if (bytes.undefined(address)) damaged(what + " records no root group");
    return "";
  } catch (const Refusal& r) {
    return r.what + (r.damaged ? "; the file is damaged" : "");
  }
}

std::string check_attribute_storage(const std::filesystem::path& file, const Hdf5Addressing& at,
                                    std::uint64_t address, const std::string& header_name) {
  return check_object_header(file, at, address, header_name);
}

std::string check_object_header(const std::filesystem::path& file, const Hdf5Addressing& at,
                                std::uint64_t address, const std::string& header_name) {
  // The checks name the header "it" and its parts "its ...", after the header's own name.
  std::uint64_t start = 0;
  std::string header = header_name;
  try {
    start = checked_add(at.base, address, "it");
    header += " (at byte " + str(start) + ")";
    check_field_sizes(at);
    FileBytes bytes(file, at);
    check_header(bytes, start);
    return "";
  } catch (const Refusal& r) {
    return r.damaged ? header + " is damaged: " + r.what : header + " " + r.what;
  }
}

std::string check_group_symbol_table(const std::filesystem::path& file, const Hdf5Addressing& at,
                                     std::uint64_t address, const std::string& group_name) {
  std::uint64_t start = 0;
  SymbolTableMessage table;
  try {
    start = checked_add(at.base, address, "it");
    check_field_sizes(at);
    FileBytes bytes(file, at);
    check_header(bytes, start, &table);
  } catch (const Refusal& r) {
    const std::string header = group_name + "'s object header (at byte " + str(start) + ")";
    return r.damaged ? header + " is damaged: " + r.what : header + " " + r.what;
  }
  if (!table.present) return "";
  try {
    FileBytes bytes(file, at);
    check_symbol_table(bytes, table.btree, table.heap);
    return "";
  } catch (const Refusal& r) {
    const std::string table_name = group_name + "'s symbol table";
    return r.damaged ? table_name + " is damaged: " + r.what : table_name + " " + r.what;
  }
}

}  // namespace gladius::data_detail
