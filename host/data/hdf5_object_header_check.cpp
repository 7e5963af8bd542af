#include "host/data/hdf5_object_header_check.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <string_view>
#include <tuple>
#include <utility>
#include <vector>

namespace gladius::data_detail {
namespace {

// Layouts of the HDF5 file format (superblock versions 0 to 3, object header versions 1 and 2,
// fractal heap and v2 B-tree version 0), as HDF5 1.10 reads them. All fields little-endian.
constexpr std::string_view kSuperblockSignature = "\x89HDF\r\n\x1a\n";
constexpr unsigned kDataspaceMessage = 0x01;
constexpr unsigned kDatatypeMessage = 0x03;
constexpr unsigned kOldFillValueMessage = 0x04;
constexpr unsigned kFillValueMessage = 0x05;
constexpr unsigned kExternalFilesMessage = 0x07;
constexpr unsigned kLayoutMessage = 0x08;
constexpr unsigned kFilterPipelineMessage = 0x0B;
constexpr unsigned kAttributeMessage = 0x0C;
constexpr unsigned kContinuationMessage = 0x10;
constexpr unsigned kAttributeInfoMessage = 0x15;
constexpr unsigned kSymbolTableMessage = 0x11;
constexpr unsigned kMessageShared = 0x02;     // a message flag: the data is a reference elsewhere
constexpr unsigned kHugeObjectIndex = 1;      // v2 B-tree types: a fractal heap's huge objects,
constexpr unsigned kDenseNameIndex = 8;       // and the attribute names of a dense store
constexpr std::size_t kNameRecordBytes = 17;  // heap ID 8, flags 1, creation order 4, hash 4
constexpr std::size_t kHeapIdBytes = 8;
constexpr std::size_t kMaxRank = 32;     // H5S_MAX_RANK
constexpr std::size_t kMaxFilters = 32;  // H5Z_MAX_NFILTERS
constexpr unsigned kFixedPointClass = 0;

// Bounds on structures that could otherwise be followed forever: far above what any writer
// produces (a root group's header holds a few chunks; datatypes nest a few levels).
constexpr std::size_t kMaxHeaderChunks = 1024;
constexpr int kMaxTypeNesting = 32;
constexpr unsigned kMaxBtreeDepth = 16;
constexpr std::size_t kMaxBtreeNodes = std::size_t{1} << 16;
constexpr std::uint64_t kMaxDirectBlockBytes = std::uint64_t{1} << 31;

using Bytes = std::vector<unsigned char>;

// Why a structure cannot be handed to HDF5: damage, or a form gladius does not parse.
struct Refusal {
  bool damaged;
  std::string what;
};
[[noreturn]] void damaged(std::string what) {
  throw Refusal{true, std::move(what)};
}
[[noreturn]] void unsupported(std::string what) {
  throw Refusal{false, std::move(what)};
}
// A version HDF5 1.10 does not know: damage, or a format newer than it reads.
[[noreturn]] void unknown_version(const std::string& what, std::uint64_t version,
                                  const char* known) {
  unsupported("has " + what + " of version " + std::to_string(version) +
              ", which HDF5 1.10 does not read (it reads " + known +
              "; the file is damaged or was written by a newer HDF5)");
}

std::string str(std::uint64_t v) {
  return std::to_string(v);
}

std::uint64_t little_endian(const unsigned char* p, std::size_t bytes) {
  std::uint64_t v = 0;
  for (std::size_t i = bytes; i-- > 0;) v = (v << 8) | p[i];
  return v;
}

std::uint64_t checked_add(std::uint64_t a, std::uint64_t b, const std::string& what) {
  std::uint64_t out = 0;
  if (__builtin_add_overflow(a, b, &out)) damaged(what + " lies beyond any file's addresses");
  return out;
}

std::uint64_t checked_mul(std::uint64_t a, std::uint64_t b, const std::string& what) {
  std::uint64_t out = 0;
  if (__builtin_mul_overflow(a, b, &out)) damaged(what + " is larger than any file");
  return out;
}

bool power_of_two(std::uint64_t v) {
  return v != 0 && (v & (v - 1)) == 0;
}

unsigned log2_floor(std::uint64_t v) {
  return v == 0 ? 0 : 63u - unsigned(__builtin_clzll(v));
}

// Bytes HDF5 takes to store values up to `max` (H5VM_limit_enc_size).
std::size_t bytes_to_encode(std::uint64_t max) {
  return log2_floor(max) / 8 + 1;
}

// Little-endian fields read in order from `size` bytes, each checked to lie within them.
class Fields {
 public:
  Fields(const unsigned char* data, std::size_t size, std::string what)
      : data_(data), size_(size), what_(std::move(what)) {}

  std::uint64_t take(std::size_t bytes) {
    need(bytes);
    const std::uint64_t v = little_endian(data_ + used_, bytes);
    used_ += bytes;
    return v;
  }
  void skip(std::uint64_t bytes) {
    need(bytes);
    used_ += static_cast<std::size_t>(bytes);
  }
  // The length of the NUL-terminated name that starts here; the NUL must lie within the bytes.
  std::size_t name_length(const char* of) {
    const void* nul = std::memchr(data_ + used_, 0, size_ - used_);
    if (nul == nullptr) damaged(what_ + ": " + of + " is not NUL-terminated within its bytes");
    return static_cast<std::size_t>(static_cast<const unsigned char*>(nul) - (data_ + used_));
  }
  std::size_t used() const { return used_; }
  const std::string& what() const { return what_; }

 private:
  void need(std::uint64_t bytes) const {
    if (bytes > size_ - used_) {
      damaged(what_ + " needs more than its " + str(size_) + " bytes (it is cut short)");
    }
  }
  const unsigned char* data_;
  std::size_t size_;
  std::size_t used_ = 0;
  std::string what_;
};

// The file, read in ranges that must lie within it.
class FileBytes {
 public:
  FileBytes(const std::filesystem::path& file, const Hdf5Addressing& at)
      : at_(at), in_(file, std::ios::binary) {
    if (!in_) unsupported("cannot be read");
  }

  const Hdf5Addressing& addressing() const { return at_; }

  bool undefined(std::uint64_t address) const {
    const std::size_t bits = 8 * at_.address_bytes;
    return address == (bits >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << bits) - 1);
  }

  // The file offset of `address`, which must be defined.
  std::uint64_t offset_of(std::uint64_t address, const std::string& what) const {
    if (undefined(address)) damaged(what + " has no address (it is recorded as undefined)");
    return checked_add(at_.base, address, what);
  }

  // The `size` bytes at file offset `offset`, all of which must lie in the file.
  Bytes read(std::uint64_t offset, std::uint64_t size, const std::string& what) {
    if (offset > at_.file_bytes || size > at_.file_bytes - offset) {
      damaged(what + " (" + str(size) + " bytes at byte " + str(offset) +
              ") runs past the file's end (" + str(at_.file_bytes) + " bytes)");
    }
    Bytes out(static_cast<std::size_t>(size));
    in_.clear();
    in_.seekg(static_cast<std::streamoff>(offset));
    if (!in_.read(reinterpret_cast<char*>(out.data()), static_cast<std::streamsize>(size))) {
      damaged(what + " (at byte " + str(offset) + ") cannot be read");
    }
    return out;
  }

 private:
  Hdf5Addressing at_;
  std::ifstream in_;
};

std::size_t pad8(std::size_t v) {
  return (v + 7) & ~std::size_t{7};
}

// A datatype description, parsed as HDF5's decoder walks it; returns the type's size, the
// bytes of one value. Each size is checked to agree with what HDF5 later computes from the
// parts (an enum's base, an array's elements, a variable-length value's stored reference), so
// that buffers sized by the one are never filled by the other: HDF5 1.10.8 copies an enum's
// values by the enum's size into a buffer its decoder sized by the base's (H5T_copy, as opening
// a dataset does; fuzz/regressions/fuzz_minari_reader/dataset-enum-larger-than-its-base.hdf5).
// The type's class is left in `type_class_out` when given.
std::uint64_t parse_datatype(Fields& f, const Hdf5Addressing& at, int depth,
                             unsigned* type_class_out = nullptr) {
  if (depth > kMaxTypeNesting) {
    damaged(f.what() + " nests datatypes more than " + str(kMaxTypeNesting) + " deep");
  }
  const std::uint64_t word = f.take(4);
  const auto type_class = static_cast<unsigned>(word & 0x0f);
  const auto version = static_cast<unsigned>((word >> 4) & 0x0f);
  const std::uint64_t bits = word >> 8;
  if (version < 1 || version > 3) {
    unknown_version(f.what(), version, "1 to 3");
  }
  const std::uint64_t size = f.take(4);
  if (size == 0) damaged(f.what() + " is a type of 0 bytes");
  if (type_class_out != nullptr) *type_class_out = type_class;
  switch (type_class) {
    case 0:  // fixed-point: bit offset, precision
    case 4:  // bitfield: the same
      f.skip(4);
      break;
    case 1:  // floating point: bit offset, precision, exponent and mantissa fields, bias
      f.skip(12);
      break;
    case 2:  // time: precision
      f.skip(2);
      break;
    case 3:  // string
    case 7:  // reference
      break;
    case 5:  // opaque: a tag whose padded length the class bits give
      f.skip(bits & 0xff);
      break;
    case 6: {  // compound
      const std::uint64_t members = bits & 0xffff;
      if (members == 0) damaged(f.what() + " holds a compound without members");
      for (std::uint64_t m = 0; m < members; ++m) {
        const std::size_t name = f.name_length("a compound member's name");
        f.skip(version >= 3 ? name + 1 : (name + 8) / 8 * 8);
        const std::uint64_t offset = f.take(version >= 3 ? bytes_to_encode(size) : 4);
        std::uint64_t elements = 1;
        if (version == 1) {  // the member's own array dimensions, before array types existed
          const std::uint64_t rank = f.take(1);
          if (rank > 4) {
            damaged(f.what() + " holds a compound member of " + str(rank) +
                    " dimensions (at most 4)");
          }
          f.skip(3 + 4 + 4);
          for (int d = 0; d < 4; ++d) {
            const std::uint64_t dim = f.take(4);
            if (static_cast<std::uint64_t>(d) < rank) {
              elements = checked_mul(elements, dim, f.what() + "'s compound member");
            }
          }
        }
        const std::uint64_t member_bytes =
            checked_mul(parse_datatype(f, at, depth + 1), elements, f.what() + "'s member");
        if (offset > size || member_bytes > size - offset) {
          damaged(f.what() + " holds a compound member at offset " + str(offset) + " of " +
                  str(member_bytes) + " bytes, past the compound's " + str(size));
        }
      }
      break;
    }
    case 8: {  // enumeration: a base type, then the names, then the values
      const std::uint64_t members = bits & 0xffff;
      unsigned base_class = 0;
      const std::uint64_t base = parse_datatype(f, at, depth + 1, &base_class);
      if (base_class != kFixedPointClass) {
        damaged(f.what() + " holds an enum over a type of class " + str(base_class) +
                " (an enum's base is an integer)");
      }
      if (base != size) {
        damaged(f.what() + " holds a " + str(size) + "-byte enum over a " + str(base) +
                "-byte base (the sizes must agree)");
      }
      for (std::uint64_t m = 0; m < members; ++m) {
        const std::size_t name = f.name_length("an enum member's name");
        f.skip(version >= 3 ? name + 1 : (name + 8) / 8 * 8);
      }
      f.skip(checked_mul(members, base, f.what() + "'s enum values"));
      break;
    }
    case 9: {  // variable length: a base type; each value is stored as a global heap reference
      parse_datatype(f, at, depth + 1);
      const std::uint64_t stored = 4 + at.address_bytes + 4;
      if (size != stored) {
        damaged(f.what() + " holds a variable-length type of " + str(size) +
                " bytes; its stored form takes " + str(stored));
      }
      break;
    }
    case 10: {  // array
      if (version < 2) damaged(f.what() + " holds an array type of version 1");
      const std::uint64_t rank = f.take(1);
      if (rank > kMaxRank) {
        damaged(f.what() + " holds an array of " + str(rank) + " dimensions (at most 32)");
      }
      if (version < 3) f.skip(3);
      std::uint64_t elements = 1;
      for (std::uint64_t d = 0; d < rank; ++d) {
        elements = checked_mul(elements, f.take(4), f.what() + "'s array");
      }
      if (version < 3) f.skip(4 * rank);  // dimension permutation
      const std::uint64_t base = parse_datatype(f, at, depth + 1);
      if (checked_mul(elements, base, f.what() + "'s array") != size) {
        damaged(f.what() + " holds a " + str(size) + "-byte array of " + str(elements) +
                " elements of " + str(base) + " bytes");
      }
      break;
    }
    default:
      damaged(f.what() + " holds a type of unknown class " + str(type_class));
  }
  return size;
}

// A dataspace description; returns how many values it holds, and leaves its rank in
// `rank_out` when given.
std::uint64_t parse_dataspace(Fields& f, const Hdf5Addressing& at,
                              std::uint64_t* rank_out = nullptr) {
  const std::uint64_t version = f.take(1);
  if (version < 1 || version > 2) {
    unknown_version(f.what(), version, "1 and 2");
  }
  const std::uint64_t rank = f.take(1);
  if (rank > kMaxRank) {
    damaged(f.what() + " is of " + str(rank) + " dimensions (at most 32)");
  }
  if (rank_out != nullptr) *rank_out = rank;
  const std::uint64_t flags = f.take(1);
  bool null = false;
  if (version == 2) {
    const std::uint64_t kind = f.take(1);  // scalar, simple or null
    if (kind > 2) damaged(f.what() + " is of unknown kind " + str(kind));
    null = kind == 2;
  } else {
    f.skip(5);
  }
  std::uint64_t elements = 1;
  for (std::uint64_t d = 0; d < rank; ++d) {
    elements = checked_mul(elements, f.take(at.length_bytes), f.what() + "'s dataspace");
  }
  if (flags & 1) f.skip(rank * at.length_bytes);      // maximum dimensions
  if (version == 1 && (flags & 2)) f.skip(rank * 4);  // permutation indices
  return null ? 0 : elements;
}

// One attribute message (as in an object header or a dense store's heap object): its name,
// datatype and dataspace must fit the sizes it states, and those and its values must fit
// within the message.
void check_attribute_message(const unsigned char* data, std::size_t size, const Hdf5Addressing& at,
                             const std::string& what) {
  Fields f(data, size, what);
  const std::uint64_t version = f.take(1);
  if (version < 1 || version > 3) {
    unknown_version(what, version, "1 to 3");
  }
  const std::uint64_t flags = f.take(1);  // reserved in version 1
  if (version >= 2 && flags > 3) damaged(what + " has unknown flags " + str(flags));
  if (version >= 2 && flags != 0) {
    unsupported(std::string("keeps the ") + (flags & 1 ? "datatype" : "dataspace") + " of " + what +
                " in another object (shared), which gladius does not read");
  }
  const std::size_t name_bytes = static_cast<std::size_t>(f.take(2));
  const std::size_t type_bytes = static_cast<std::size_t>(f.take(2));
  const std::size_t space_bytes = static_cast<std::size_t>(f.take(2));
  if (version == 3) f.skip(1);  // the name's character set
  // Version 1 pads each part to 8 bytes.
  auto span = [&](std::size_t v) { return version == 1 ? pad8(v) : v; };
  const std::size_t name_at = f.used();
  const std::size_t type_at = name_at + span(name_bytes);
  const std::size_t space_at = type_at + span(type_bytes);
  const std::size_t values_at = space_at + span(space_bytes);
  if (values_at > size) {
    damaged(what + " claims a " + str(name_bytes) + "-byte name, a " + str(type_bytes) +
            "-byte datatype and a " + str(space_bytes) + "-byte dataspace (" + str(values_at) +
            " bytes with its header" + (version == 1 ? " and padding" : "") + ") but holds " +
            str(size));
  }
  if (name_bytes == 0 || data[name_at + name_bytes - 1] != 0 ||
      std::memchr(data + name_at, 0, name_bytes - 1) != nullptr) {
    damaged(what + "'s name is not NUL-terminated at the end of its declared " + str(name_bytes) +
            " bytes");
  }
  const std::string named = what + " (\"" +
                            std::string(reinterpret_cast<const char*>(data + name_at),
                                        name_bytes == 0 ? 0 : name_bytes - 1) +
                            "\")";
  Fields type(data + type_at, type_bytes, named + "'s datatype");
  const std::uint64_t value_bytes = parse_datatype(type, at, 0);
  Fields space(data + space_at, space_bytes, named + "'s dataspace");
  const std::uint64_t values = parse_dataspace(space, at);
  const std::uint64_t all = checked_mul(values, value_bytes, named + "'s value");
  if (all > size - values_at) {
    damaged(named + " holds " + str(values) + " value(s) of " + str(value_bytes) + " bytes (" +
            str(all) + ") but has only " + str(size - values_at) +
            " bytes left after its name, datatype and dataspace");
  }
}

// Calls `visit` on every record of the v2 B-tree `what` at `address`, of `type` and
// `record_bytes`-byte records, after checking each node holds no more records than fit in it:
// HDF5 sizes its buffers by that and fills them by the count the node's parent states.
template <class Visit>
void walk_btree(FileBytes& file, std::uint64_t address, const std::string& what, unsigned type,
                std::size_t record_bytes, Visit&& visit) {
  const Hdf5Addressing& at = file.addressing();
  const std::size_t a = at.address_bytes, l = at.length_bytes;
  const std::uint64_t at_byte = file.offset_of(address, what);
  const Bytes header = file.read(at_byte, 4 + 1 + 1 + 4 + 2 + 2 + 1 + 1 + a + 2 + l + 4, what);
  if (std::memcmp(header.data(), "BTHD", 4) != 0 || header[4] != 0) {
    damaged(what + " (at byte " + str(at_byte) + ") lacks the \"BTHD\" signature of version 0");
  }
  Fields f(header.data() + 5, header.size() - 5, what);
  const std::uint64_t stored_type = f.take(1);
  const std::uint64_t node_bytes = f.take(4);
  const std::uint64_t stored_record_bytes = f.take(2);
  const std::uint64_t depth = f.take(2);
  f.skip(2);  // split and merge percentages
  const std::uint64_t root = f.take(a);
  const std::uint64_t root_records = f.take(2);
  if (stored_type != type || stored_record_bytes != record_bytes) {
    damaged(what + " is a B-tree of type " + str(stored_type) + " with " +
            str(stored_record_bytes) + "-byte records, not type " + str(type) + " with " +
            str(record_bytes));
  }
  constexpr std::uint64_t kNodePrefix = 4 + 1 + 1 + 4;  // signature, version, type, checksum
  if (node_bytes < kNodePrefix + record_bytes || depth > kMaxBtreeDepth) {
    damaged(what + " has " + str(node_bytes) + "-byte nodes and depth " + str(depth));
  }
  // Records per node and the widths of child pointers at each depth, as HDF5 computes them
  // (H5B2__hdr_init).
  std::vector<std::uint64_t> max_records(depth + 1), all_records(depth + 1);
  std::vector<std::size_t> pointer_bytes(depth + 1, 0), all_bytes(depth + 1, 0);
  max_records[0] = (node_bytes - kNodePrefix) / record_bytes;
  all_records[0] = max_records[0];
  const std::size_t count_bytes = bytes_to_encode(max_records[0]);
  for (std::uint64_t d = 1; d <= depth; ++d) {
    pointer_bytes[d] = a + count_bytes + (d > 1 ? all_bytes[d - 1] : 0);
    const std::uint64_t overhead = kNodePrefix + pointer_bytes[d];
    max_records[d] =
        node_bytes > overhead ? (node_bytes - overhead) / (record_bytes + pointer_bytes[d]) : 0;
    if (max_records[d] == 0) damaged(what + "'s nodes of depth " + str(d) + " hold no records");
    all_records[d] = checked_add(checked_mul(max_records[d] + 1, all_records[d - 1], what),
                                 max_records[d], what);
    all_bytes[d] = bytes_to_encode(all_records[d]);
  }
  if (file.undefined(root)) {
    if (root_records != 0) damaged(what + " has " + str(root_records) + " records and no root");
    return;
  }
  struct Node {
    std::uint64_t address, depth, records;
  };
  std::vector<Node> pending{{root, depth, root_records}};
  std::set<std::uint64_t> visited;
  std::size_t record_number = 0;
  while (!pending.empty()) {
    const Node node = pending.back();
    pending.pop_back();
    const std::string name = what + "'s node";
    const std::uint64_t node_at = file.offset_of(node.address, name);
    if (!visited.insert(node_at).second) {
      damaged(what + " leads to the node at byte " + str(node_at) + " twice (a cycle)");
    }
    if (visited.size() > kMaxBtreeNodes) {
      damaged(what + " has more than " + str(kMaxBtreeNodes) + " nodes");
    }
    if (node.records > max_records[node.depth]) {
      damaged(name + " at byte " + str(node_at) + " claims " + str(node.records) +
              " records; at most " + str(max_records[node.depth]) + " fit its " + str(node_bytes) +
              " bytes");
    }
    const Bytes bytes = file.read(node_at, node_bytes, name);
    const char* signature = node.depth == 0 ? "BTLF" : "BTIN";
    if (std::memcmp(bytes.data(), signature, 4) != 0 || bytes[4] != 0 || bytes[5] != type) {
      damaged(name + " at byte " + str(node_at) + " lacks the \"" + signature +
              "\" signature of version 0 and type " + str(type));
    }
    Fields n(bytes.data() + 6, bytes.size() - 6, name + " at byte " + str(node_at));
    for (std::uint64_t r = 0; r < node.records; ++r) {
      const std::size_t record_at = 6 + n.used();
      n.skip(record_bytes);
      visit(bytes.data() + record_at, record_number++);
    }
    if (node.depth == 0) continue;
    for (std::uint64_t c = 0; c <= node.records; ++c) {
      const std::uint64_t child = n.take(a);
      const std::uint64_t child_records = n.take(count_bytes);
      if (node.depth > 1) n.skip(all_bytes[node.depth - 1]);
      pending.push_back({child, node.depth - 1, child_records});
    }
  }
}

// The fractal heap of a dense attribute store, far enough to find each object's bytes.
class FractalHeap {
 public:
  FractalHeap(FileBytes& file, std::uint64_t address)
      : file_(file), what_("its dense attribute heap") {
    const Hdf5Addressing& at = file.addressing();
    const std::size_t a = at.address_bytes, l = at.length_bytes;
    offset_ = file.offset_of(address, what_);
    const std::size_t header_bytes = 4 + 1 + 2 + 2 + 1 + 4 + l + a + l + a + 8 * l + 2 + l + l + 2 +
                                     2 + a + 2 + 4;  // without I/O filter information
    const Bytes header = file.read(offset_, header_bytes, what_ + "'s header");
    if (std::memcmp(header.data(), "FRHP", 4) != 0 || header[4] != 0) {
      damaged(what_ + " (at byte " + str(offset_) + ") lacks the \"FRHP\" signature of version 0");
    }
    Fields f(header.data() + 5, header.size() - 5, what_ + "'s header");
    const std::uint64_t id_bytes = f.take(2);
    const std::uint64_t filter_bytes = f.take(2);
    const std::uint64_t flags = f.take(1);
    max_object_ = f.take(4);
    f.skip(l);  // the next huge object's ID
    huge_index_ = f.take(a);
    f.skip(l + a);  // free space, free-space manager
    managed_size_ = f.take(l);
    f.skip(7 * l);  // allocated space, iterator, object counts and sizes
    width_ = f.take(2);
    start_block_ = f.take(l);
    max_direct_ = f.take(l);
    max_index_ = f.take(2);
    f.skip(2);  // starting rows of the root indirect block
    root_ = f.take(a);
    root_rows_ = f.take(2);
    checksummed_ = (flags & 2) != 0;
    if (filter_bytes != 0) {
      unsupported(
          "keeps its attributes in a filtered (compressed) heap, which gladius does not read");
    }
    if (!power_of_two(width_) || width_ > 65536 || !power_of_two(start_block_) ||
        !power_of_two(max_direct_) || max_direct_ < start_block_ ||
        max_direct_ > kMaxDirectBlockBytes || max_index_ == 0 || max_index_ > 64) {
      damaged(what_ + " has an impossible block table (width " + str(width_) + ", blocks " +
              str(start_block_) + " to " + str(max_direct_) + " bytes, " + str(max_index_) +
              "-bit offsets)");
    }
    start_bits_ = log2_floor(start_block_);
    first_row_bits_ = start_bits_ + log2_floor(width_);
    if (first_row_bits_ > max_index_) {
      damaged(what_ + "'s first row of blocks (" + str(first_row_bits_) +
              " bits) exceeds its offsets (" + str(max_index_) + " bits)");
    }
    max_root_rows_ = max_index_ - first_row_bits_ + 1;
    max_direct_rows_ = log2_floor(max_direct_) - start_bits_ + 2;
    if (root_rows_ > max_root_rows_) {
      damaged(what_ + "'s root block claims " + str(root_rows_) + " rows; at most " +
              str(max_root_rows_) + " fit its offsets");
    }
    offset_bytes_ = (max_index_ + 7) / 8;
    length_bytes_ =
        std::min<std::size_t>((log2_floor(max_direct_) + 7) / 8, bytes_to_encode(max_object_));
    // Huge objects' addresses and lengths are in their IDs when both fit, else in an index.
    huge_direct_ = at.address_bytes + at.length_bytes <= kHeapIdBytes - 1;
    huge_id_bytes_ = huge_direct_ ? 0 : kHeapIdBytes - 1;
    if (id_bytes != kHeapIdBytes || 1 + offset_bytes_ + length_bytes_ > kHeapIdBytes) {
      damaged(what_ + " has " + str(id_bytes) + "-byte object IDs needing " +
              str(1 + offset_bytes_ + length_bytes_) + " bytes; its index stores 8");
    }
    // HDF5's row table: rows 0 and 1 hold blocks of the starting size, each later row blocks
    // twice as large as the row before.
    for (std::uint64_t row = 0; row < max_root_rows_; ++row) {
      row_size_[row] = row == 0 ? start_block_ : start_block_ << (row - 1);
      row_offset_[row] = row == 0 ? 0 : (start_block_ * width_) << (row - 1);
    }
  }

  // Where in the file the bytes of the object `id` lie: its offset and its length.
  std::pair<std::uint64_t, std::uint64_t> locate(const unsigned char* id, const std::string& what) {
    const unsigned kind = (id[0] >> 4) & 3;
    if ((id[0] >> 6) != 0 || kind == 3) {
      damaged(what + " has a heap ID of unknown form (" + str(id[0]) + ")");
    }
    if (kind == 1) return huge_object(id, what);
    if (kind == 2) damaged(what + " is a tiny heap object, too small for an attribute");
    const std::uint64_t offset = little_endian(id + 1, offset_bytes_);
    const std::uint64_t length = little_endian(id + 1 + offset_bytes_, length_bytes_);
    if (offset == 0 || offset > managed_size_ || length == 0 || length > max_direct_ ||
        length > max_object_) {
      damaged(what + " lies at heap offset " + str(offset) + " with " + str(length) +
              " bytes, outside the heap's " + str(managed_size_) + " bytes of objects");
    }
    std::uint64_t block_address = root_;
    std::uint64_t block_size = start_block_;
    std::uint64_t block_offset = 0;  // of the block, in the heap's offsets
    if (root_rows_ > 0) {
      std::uint64_t rows = root_rows_;
      for (int level = 0;; ++level) {
        const std::uint64_t entry = find_entry(block_address, rows, block_offset, offset, what);
        const std::uint64_t row = entry / width_, column = entry % width_;
        block_offset = checked_add(block_offset, row_offset_[row] + column * row_size_[row], what_);
        block_size = row_size_[row];
        block_address = entry_address_;
        if (row < max_direct_rows_) break;
        const std::uint64_t child_rows = log2_floor(row_size_[row]) - first_row_bits_ + 1;
        if (child_rows >= rows || level >= 64) {
          damaged(what_ + " nests an indirect block of " + str(child_rows) + " rows in one of " +
                  str(rows));
        }
        rows = child_rows;
      }
    }
    return direct_block_object(block_address, block_size, block_offset, offset, length, what);
  }

 private:
  // An object too large for a heap block (over the heap's largest managed object), stored
  // whole elsewhere in the file; HDF5 reads exactly its length.
  std::pair<std::uint64_t, std::uint64_t> huge_object(const unsigned char* id,
                                                      const std::string& what) {
    const Hdf5Addressing& at = file_.addressing();
    std::uint64_t address = 0, length = 0;
    if (huge_direct_) {
      address = little_endian(id + 1, at.address_bytes);
      length = little_endian(id + 1 + at.address_bytes, at.length_bytes);
    } else {
      if (!huge_read_) {
        huge_read_ = true;
        if (!file_.undefined(huge_index_)) {
          // Records: the object's address, its length, its ID.
          walk_btree(
              file_, huge_index_, what_ + "'s huge-object index", kHugeObjectIndex,
              at.address_bytes + 2 * at.length_bytes,
              [&](const unsigned char* record, std::size_t) {
                huge_[little_endian(record + at.address_bytes + at.length_bytes, at.length_bytes)] =
                    {little_endian(record, at.address_bytes),
                     little_endian(record + at.address_bytes, at.length_bytes)};
              });
        }
      }
      const std::uint64_t key = little_endian(id + 1, huge_id_bytes_);
      const auto found = huge_.find(key);
      if (found == huge_.end()) {
        damaged(what + " is huge object " + str(key) + ", which " + what_ +
                "'s huge-object index does not hold");
      }
      std::tie(address, length) = found->second;
    }
    const std::uint64_t offset = file_.offset_of(address, what);
    if (offset > at.file_bytes || length > at.file_bytes - offset) {
      damaged(what + " (a huge heap object of " + str(length) + " bytes at byte " + str(offset) +
              ") runs past the file's end (" + str(at.file_bytes) + " bytes)");
    }
    return {offset, length};
  }

  // The entry of the indirect block at `address` (of `rows` rows, heap offset `block_offset`)
  // whose block holds heap offset `offset`; its child's address is left in entry_address_.
  std::uint64_t find_entry(std::uint64_t address, std::uint64_t rows, std::uint64_t block_offset,
                           std::uint64_t offset, const std::string& what) {
    const Hdf5Addressing& at = file_.addressing();
    const std::string block = what_ + "'s indirect block";
    const std::uint64_t at_byte = file_.offset_of(address, block);
    const std::size_t prefix = 4 + 1 + at.address_bytes + offset_bytes_;
    const std::uint64_t entries = rows * width_;
    const Bytes bytes = file_.read(at_byte, prefix + entries * at.address_bytes + 4,
                                   block + " (" + str(rows) + " rows)");
    check_block_prefix(bytes, "FHIB", block_offset, block, at_byte);
    // The heap offset's row and column, as HDF5 computes them (H5HF__dtable_lookup).
    const std::uint64_t relative = offset - block_offset;
    std::uint64_t row = 0, column = 0;
    if (relative < start_block_ * width_) {
      column = relative / start_block_;
    } else {
      const unsigned high = log2_floor(relative);
      row = high - first_row_bits_ + 1;
      if (row < rows) column = (relative - (std::uint64_t{1} << high)) / row_size_[row];
    }
    if (row >= rows) {
      damaged(what + " lies at heap offset " + str(offset) + ", past the " + str(rows) +
              " rows of the indirect block at byte " + str(at_byte));
    }
    const std::uint64_t entry = row * width_ + column;
    entry_address_ =
        little_endian(bytes.data() + prefix + entry * at.address_bytes, at.address_bytes);
    if (file_.undefined(entry_address_)) {
      damaged(what + " lies at heap offset " + str(offset) +
              ", in a block the heap never allocated");
    }
    return entry;
  }

  std::pair<std::uint64_t, std::uint64_t> direct_block_object(
      std::uint64_t address, std::uint64_t size, std::uint64_t block_offset, std::uint64_t offset,
      std::uint64_t length, const std::string& what) {
    const std::string block = what_ + "'s direct block";
    const std::uint64_t at_byte = file_.offset_of(address, block);
    // HDF5 reads the whole block.
    const Bytes bytes = file_.read(at_byte, size, block);
    check_block_prefix(bytes, "FHDB", block_offset, block, at_byte);
    const std::uint64_t prefix =
        4 + 1 + file_.addressing().address_bytes + offset_bytes_ + (checksummed_ ? 4 : 0);
    const std::uint64_t within = offset - block_offset;
    if (within < prefix || within > size || length > size - within) {
      damaged(what + " (" + str(length) + " bytes at heap offset " + str(offset) +
              ") does not lie within the data of its " + str(size) + "-byte block at byte " +
              str(at_byte));
    }
    return {at_byte + within, length};
  }

  // A heap block begins with its signature, version 0, the heap's address and its own offset
  // in the heap, which HDF5 trusts when it finds an object in it.
  void check_block_prefix(const Bytes& bytes, const char* signature, std::uint64_t block_offset,
                          const std::string& block, std::uint64_t at_byte) const {
    const std::size_t a = file_.addressing().address_bytes;
    if (bytes.size() < 5 + a + offset_bytes_ || std::memcmp(bytes.data(), signature, 4) != 0 ||
        bytes[4] != 0) {
      damaged(block + " at byte " + str(at_byte) + " lacks the \"" + signature +
              "\" signature of version 0");
    }
    const std::uint64_t heap = little_endian(bytes.data() + 5, a);
    const std::uint64_t stored = little_endian(bytes.data() + 5 + a, offset_bytes_);
    if (checked_add(file_.addressing().base, heap, block) != offset_ || stored != block_offset) {
      damaged(block + " at byte " + str(at_byte) + " records heap offset " + str(stored) +
              " (expected " + str(block_offset) + ") or another heap");
    }
  }

  FileBytes& file_;
  std::string what_;
  std::uint64_t offset_ = 0;  // of the heap's header in the file
  std::uint64_t max_object_ = 0, managed_size_ = 0, width_ = 0, start_block_ = 0;
  std::uint64_t max_direct_ = 0, max_index_ = 0, root_ = 0, root_rows_ = 0;
  bool checksummed_ = false;
  unsigned start_bits_ = 0;
  std::uint64_t first_row_bits_ = 0, max_root_rows_ = 0, max_direct_rows_ = 0;
  std::size_t offset_bytes_ = 0, length_bytes_ = 0;
  std::array<std::uint64_t, 65> row_size_{}, row_offset_{};
  std::uint64_t entry_address_ = 0;
  std::uint64_t huge_index_ = 0;
  bool huge_direct_ = false;
  std::size_t huge_id_bytes_ = 0;
  std::map<std::uint64_t, std::pair<std::uint64_t, std::uint64_t>> huge_;  // ID: address, length
  bool huge_read_ = false;
};

// The dense attribute store an attribute info message names: every attribute its name index
// holds is checked as a message.
void check_dense_attributes(FileBytes& file, std::uint64_t heap_address,
                            std::uint64_t index_address) {
  if (file.undefined(index_address)) {
    damaged("its attribute info names a dense attribute heap but no name index");
  }
  FractalHeap heap(file, heap_address);
  walk_btree(file, index_address, "its attribute name index", kDenseNameIndex, kNameRecordBytes,
             [&](const unsigned char* record, std::size_t i) {
               const std::string what = "densely stored attribute " + str(i);
               if (record[kHeapIdBytes] & kMessageShared) {
                 unsupported("keeps " + what + " as a shared message, which gladius does not read");
               }
               const auto [offset, length] = heap.locate(record, what);
               const Bytes message = file.read(offset, length, what);
               check_attribute_message(message.data(), message.size(), file.addressing(), what);
             });
}

// What a dataset's header states across its messages, from the first message of each kind
// (the one HDF5 reads), for the checks that compare one message with another.
struct DatasetParts {
  bool has_space = false, has_type = false, has_fill = false, has_layout = false;
  std::uint64_t rank = 0, values = 0;  // the dataspace's
  std::uint64_t value_bytes = 0;       // the datatype's
  std::string fill_name;
  bool fill_is_old = false;
  std::uint64_t fill_bytes = 0;  // a defined fill value's, 0 when there is none
  std::string layout_name;
  unsigned layout_class = 0;        // 0 compact, 1 contiguous, 2 chunked
  std::uint64_t stored_bytes = 0;   // compact data's, or the contiguous storage's
  bool allocated = false;           // contiguous storage has an address and a stated size
  std::uint64_t chunk_dims = 0;     // a chunk's dimensions, the element's size among them
  std::uint64_t chunk_element = 0;  // ... which is the last (0 where not stated)
};

// A dataset message (dataspace, datatype, fill value, layout, filter pipeline) is not parsed
// when shared: its data would be a reference to the message kept elsewhere.
void refuse_shared(unsigned flags, const std::string& name) {
  if (flags & kMessageShared) {
    unsupported("keeps " + name + " in another object (shared), which gladius does not read");
  }
}

// A fill value message: HDF5 1.10.8 copies as many bytes as its size field states.
void check_fill_value(Fields& m, unsigned type, DatasetParts& parts) {
  std::uint64_t bytes = 0;
  if (type == kOldFillValueMessage) {
    bytes = m.take(4);
  } else {
    const std::uint64_t version = m.take(1);
    if (version < 1 || version > 3) unknown_version(m.what(), version, "1 to 3");
    bool defined = false;
    if (version < 3) {
      m.skip(2);  // when space is allocated, when the fill value is written
      defined = m.take(1) != 0;
    } else {
      const std::uint64_t flags = m.take(1);
      if (flags & ~std::uint64_t{0x3f}) damaged(m.what() + " has unknown flags " + str(flags));
      defined = (flags & 0x20) != 0;  // "has a value"; 0x10 marks it undefined
    }
    if (defined) bytes = m.take(4);
  }
  m.skip(bytes);
  // HDF5 prefers the new message to the old when a header holds both.
  if (!parts.has_fill || (type == kFillValueMessage && parts.fill_is_old)) {
    parts.has_fill = true;
    parts.fill_is_old = type == kOldFillValueMessage;
    parts.fill_name = m.what();
    parts.fill_bytes = bytes;
  }
}

// A layout message (versions 1 to 4): compact data must lie within it, and the storage it
// addresses within the file. The chunk index itself is left to HDF5, which checks the
// signatures and checksums of its nodes.
void check_layout(Fields& m, FileBytes& file, DatasetParts& parts) {
  const Hdf5Addressing& at = file.addressing();
  const std::uint64_t version = m.take(1);
  if (version < 1 || version > 4) unknown_version(m.what(), version, "1 to 4");
  std::uint64_t layout_class = 0, address = 0, stored = 0, chunk_dims = 0, element = 0;
  bool has_address = false;
  bool sized = true;  // contiguous storage states its size
  // Chunk dimensions: the dataspace's rank of them, then the element's size.
  auto check_chunk_dims = [&](std::uint64_t dims) {
    if (dims < 2 || dims > kMaxRank + 1) {
      damaged(m.what() + " gives chunks " + str(dims) + " dimensions (2 to 33, the last the " +
              "element's size)");
    }
  };
  if (version < 3) {
    chunk_dims = m.take(1);
    layout_class = m.take(1);
    m.skip(5);
    if (layout_class > 2) damaged(m.what() + " is of unknown class " + str(layout_class));
    if (chunk_dims == 0 || chunk_dims > kMaxRank + 1) {
      damaged(m.what() + " is of " + str(chunk_dims) + " dimensions (1 to 33)");
    }
    if (layout_class != 0) {
      address = m.take(at.address_bytes);
      has_address = true;
    }
    // The dimensions (a chunk's with the element's size last, which only versions 3 and 4 are
    // checked for); how much contiguous data these versions hold is left to HDF5, which
    // computes it from them.
    m.skip(4 * chunk_dims);
    sized = false;
    if (layout_class == 0) {
      stored = m.take(4);
      m.skip(stored);
    }
    if (layout_class == 2) {
      check_chunk_dims(chunk_dims);
    } else {
      chunk_dims = 0;
    }
  } else {
    layout_class = m.take(1);
    switch (layout_class) {
      case 0:  // compact: the data, in the message
        stored = m.take(2);
        m.skip(stored);
        break;
      case 1:  // contiguous: where the data is, and its size
        address = m.take(at.address_bytes);
        stored = m.take(at.length_bytes);
        has_address = true;
        break;
      case 2: {  // chunked
        std::size_t dim_bytes = 4;
        std::uint64_t flags = 0;
        if (version == 4) {
          flags = m.take(1);
          if (flags & ~std::uint64_t{3}) {
            damaged(m.what() + " has unknown chunk flags " + str(flags));
          }
        }
        chunk_dims = m.take(1);
        check_chunk_dims(chunk_dims);
        if (version == 3) {
          address = m.take(at.address_bytes);
          has_address = true;
        } else {
          dim_bytes = static_cast<std::size_t>(m.take(1));
          if (dim_bytes == 0 || dim_bytes > 8) {
            damaged(m.what() + " encodes chunk dimensions in " + str(dim_bytes) +
                    " bytes (1 to 8)");
          }
        }
        for (std::uint64_t d = 0; d < chunk_dims; ++d) {
          element = m.take(dim_bytes);
          if (element == 0) damaged(m.what() + " has a chunk dimension of 0");
        }
        if (version == 4) {
          const std::uint64_t index = m.take(1);
          switch (index) {
            case 1:                                        // a single chunk
              if (flags & 2) m.skip(at.length_bytes + 4);  // its filtered size and filter mask
              break;
            case 2:  // implicit
              break;
            case 3:  // fixed array: page bits
              m.skip(1);
              break;
            case 4:  // extensible array: five parameters
              m.skip(5);
              break;
            case 5:  // v2 B-tree: node size, split and merge percentages
              m.skip(6);
              break;
            default:
              damaged(m.what() + " names an unknown chunk index type " + str(index));
          }
          address = m.take(at.address_bytes);
          has_address = true;
        }
        break;
      }
      case 3:
        unsupported("keeps " + m.what() + " as a virtual dataset (data in other datasets or " +
                    "files), which gladius does not read");
      default:
        damaged(m.what() + " is of unknown class " + str(layout_class));
    }
  }
  const bool allocated = has_address && !file.undefined(address);
  if (allocated) {
    const std::uint64_t offset = file.offset_of(address, m.what());
    // A chunk index is read from where it begins; contiguous data for its whole size.
    const std::uint64_t extent = layout_class == 1 && sized ? stored : 1;
    if (offset > at.file_bytes || extent > at.file_bytes - offset) {
      damaged(m.what() + " places " +
              (layout_class != 1 ? std::string("its chunk index")
               : sized           ? str(stored) + " bytes of data"
                                 : std::string("its data")) +
              " at byte " + str(offset) + ", past the file's end (" + str(at.file_bytes) +
              " bytes)");
    }
  }
  if (!parts.has_layout) {
    parts.has_layout = true;
    parts.layout_name = m.what();
    parts.layout_class = static_cast<unsigned>(layout_class);
    parts.stored_bytes = stored;
    parts.allocated = allocated && sized;
    parts.chunk_dims = chunk_dims;
    parts.chunk_element = element;
  }
}

// A filter pipeline message: HDF5 1.10.8 takes a filter's name to its NUL wherever that is.
void check_filter_pipeline(Fields& m) {
  const std::uint64_t version = m.take(1);
  if (version < 1 || version > 2) unknown_version(m.what(), version, "1 and 2");
  const std::uint64_t filters = m.take(1);
  if (filters > kMaxFilters) {
    damaged(m.what() + " lists " + str(filters) + " filters (at most " + str(kMaxFilters) + ")");
  }
  if (version == 1) m.skip(6);
  for (std::uint64_t i = 0; i < filters; ++i) {
    const std::uint64_t id = m.take(2);
    const std::uint64_t name_bytes = version == 1 || id >= 256 ? m.take(2) : 0;
    m.skip(2);  // flags
    const std::uint64_t values = m.take(2);
    if (version == 1 && name_bytes % 8 != 0) {
      damaged(m.what() + " gives filter " + str(i) + " a name of " + str(name_bytes) +
              " bytes, not a multiple of 8");
    }
    if (name_bytes > 0) {
      const std::size_t name = m.name_length("a filter's name");
      if (name >= name_bytes) {
        damaged(m.what() + " gives filter " + str(i) + " a name not NUL-terminated within its " +
                str(name_bytes) + " bytes");
      }
      m.skip(name_bytes);
    }
    m.skip(checked_mul(values, 4, m.what() + "'s filter values"));
    if (version == 1 && values % 2 == 1) m.skip(4);
  }
}

// The messages of one dataset, compared: HDF5 1.10.8 reads data by what the dataspace and
// datatype state from storage whose size the layout states, and fills a dataset without
// storage with a fill value of the datatype's size.
void check_dataset_parts(const DatasetParts& p) {
  const bool typed = p.has_space && p.has_type;
  const std::uint64_t data_bytes =
      typed ? checked_mul(p.values, p.value_bytes, "its data") : std::uint64_t{0};
  if (p.has_type && p.has_fill && p.fill_bytes != 0 && p.fill_bytes != p.value_bytes) {
    damaged(p.fill_name + " holds a " + str(p.fill_bytes) + "-byte fill value for values of " +
            str(p.value_bytes) + " bytes");
  }
  if (!p.has_layout) return;
  if (p.layout_class == 0 && typed && p.stored_bytes != data_bytes) {
    damaged(p.layout_name + " holds " + str(p.stored_bytes) + " bytes of compact data; its " +
            str(p.values) + " values of " + str(p.value_bytes) + " bytes take " + str(data_bytes));
  }
  if (p.layout_class == 1 && typed && p.allocated && p.stored_bytes < data_bytes) {
    damaged(p.layout_name + " stores " + str(p.stored_bytes) + " bytes of contiguous data; its " +
            str(p.values) + " values of " + str(p.value_bytes) + " bytes take " + str(data_bytes));
  }
  if (p.layout_class == 2) {
    if (p.has_space && p.chunk_dims - 1 != p.rank) {
      damaged(p.layout_name + " gives chunks " + str(p.chunk_dims - 1) +
              " dimensions; the dataspace has " + str(p.rank));
    }
    if (p.has_type && p.chunk_element != 0 && p.chunk_element != p.value_bytes) {
      damaged(p.layout_name + " gives chunks " + str(p.chunk_element) + "-byte elements; the " +
              "datatype's are " + str(p.value_bytes) + " bytes");
    }
  }
}

// One message of a dataset's header, checked and its facts kept in `parts`.
void check_dataset_message(unsigned type, unsigned flags, const unsigned char* data,
                           std::size_t size, const std::string& name, FileBytes& file,
                           DatasetParts& parts) {
  const Hdf5Addressing& at = file.addressing();
  Fields m(data, size, name);
  switch (type) {
    case kDataspaceMessage: {
      refuse_shared(flags, name);
      std::uint64_t rank = 0;
      const std::uint64_t values = parse_dataspace(m, at, &rank);
      if (!parts.has_space) {
        parts.has_space = true;
        parts.rank = rank;
        parts.values = values;
      }
      break;
    }
    case kDatatypeMessage: {
      refuse_shared(flags, name);
      const std::uint64_t bytes = parse_datatype(m, at, 0);
      if (!parts.has_type) {
        parts.has_type = true;
        parts.value_bytes = bytes;
      }
      break;
    }
    case kOldFillValueMessage:
    case kFillValueMessage:
      refuse_shared(flags, name);
      check_fill_value(m, type, parts);
      break;
    case kLayoutMessage:
      check_layout(m, file, parts);
      break;
    case kFilterPipelineMessage:
      refuse_shared(flags, name);
      check_filter_pipeline(m);
      break;
    case kExternalFilesMessage:
      unsupported("keeps its data in external files (" + name +
                  "), outside this one, which gladius does not read");
    default:
      break;
  }
}

std::string message_name(unsigned type, std::size_t index) {
  switch (type) {
    case kDataspaceMessage:
      return "dataspace message " + str(index);
    case kDatatypeMessage:
      return "datatype message " + str(index);
    case kOldFillValueMessage:
      return "fill value message " + str(index);
    case kFillValueMessage:
      return "fill value message " + str(index);
    case kLayoutMessage:
      return "layout message " + str(index);
    case kFilterPipelineMessage:
      return "filter pipeline message " + str(index);
    case kExternalFilesMessage:
      return "external file list message " + str(index);
    case kAttributeMessage:
      return "attribute message " + str(index);
    case kContinuationMessage:
      return "continuation message " + str(index);
    case kAttributeInfoMessage:
      return "attribute info message " + str(index);
    default:
      return "message " + str(index) + " (type " + str(type) + ")";
  }
}

// Where an old-style group keeps its links: its symbol table message, the first in its header.
struct SymbolTableMessage {
  bool present = false;
  std::uint64_t btree = 0, heap = 0;  // addresses, from the base
};

// Every chunk of the object header at file offset `start` and every message in them; the
// attribute messages are checked, and the dense store an attribute info message names, and the
// messages opening a dataset decodes, each alone and against the others. A symbol table
// message is left in `symbol_table` when given.
void check_header(FileBytes& file, std::uint64_t start,
                  SymbolTableMessage* symbol_table = nullptr) {
  const Hdf5Addressing& at = file.addressing();
  const std::size_t a = at.address_bytes, l = at.length_bytes;
  if (start >= at.file_bytes) damaged("it begins past the file's end");
  const Bytes prefix = file.read(start, std::min<std::uint64_t>(64, at.file_bytes - start), "it");
  Fields p(prefix.data(), prefix.size(), "its prefix");
  struct Chunk {
    std::uint64_t messages_at, messages_bytes;
  };
  std::vector<Chunk> chunks;
  bool v2 = false;
  std::size_t message_header = 8;
  if (prefix[0] == 1) {
    p.skip(2);
    p.skip(2 + 4);  // message count, reference count
    const std::uint64_t size = p.take(4);
    chunks.push_back({start + 16, size});
  } else if (prefix.size() >= 4 && std::memcmp(prefix.data(), "OHDR", 4) == 0) {
    v2 = true;
    p.skip(4);
    const std::uint64_t version = p.take(1);
    const std::uint64_t flags = p.take(1);
    if (version != 2) unknown_version("an \"OHDR\" prefix", version, "2");
    if (flags & ~std::uint64_t{0x3f}) damaged("it has unknown flags " + str(flags));
    if (flags & 0x20) p.skip(16);  // access, modification, change and birth times
    if (flags & 0x10) p.skip(4);   // attribute storage phase change values
    const std::uint64_t size = p.take(std::size_t{1} << (flags & 3));
    message_header = 4 + ((flags & 0x04) ? 2 : 0);  // creation order, when tracked
    // The chunk ends with a checksum, which HDF5 reads too.
    const std::uint64_t messages_at = start + p.used();
    if (checked_add(size, 4, "its first chunk") > at.file_bytes - messages_at) {
      damaged("its first chunk (" + str(size) + " bytes of messages at byte " + str(messages_at) +
              ") runs past the file's end (" + str(at.file_bytes) + " bytes)");
    }
    chunks.push_back({messages_at, size});
  } else {
    damaged("it has neither version 1 nor the \"OHDR\" signature of version 2 (byte 0 is " +
            str(prefix[0]) + ")");
  }
  std::set<std::uint64_t> visited{start, chunks[0].messages_at};
  std::uint64_t dense_heap = 0, dense_index = 0;
  bool attribute_info = false;
  DatasetParts dataset;
  std::size_t index = 0;
  for (std::size_t c = 0; c < chunks.size(); ++c) {
    const std::string chunk_name = "its header chunk " + str(c);
    const Bytes bytes = file.read(chunks[c].messages_at, chunks[c].messages_bytes, chunk_name);
    if (!bytes.empty() && bytes.size() < message_header) {
      damaged(chunk_name + " holds " + str(bytes.size()) + " bytes, less than one message header");
    }
    for (std::size_t pos = 0; bytes.size() - pos >= message_header; ++index) {
      const unsigned char* h = bytes.data() + pos;
      const unsigned type = v2 ? h[0] : unsigned(little_endian(h, 2));
      const std::size_t size = static_cast<std::size_t>(little_endian(h + (v2 ? 1 : 2), 2));
      const unsigned flags = v2 ? h[3] : h[4];
      const std::size_t data_at = pos + message_header;
      const std::string name = message_name(type, index);
      if (size > bytes.size() - data_at) {
        damaged(name + " claims " + str(size) + " bytes but its header chunk has " +
                str(bytes.size() - data_at) + " left");
      }
      if (!v2 && size % 8 != 0) {
        damaged(name + " claims " + str(size) + " bytes, not a multiple of 8");
      }
      const unsigned char* data = bytes.data() + data_at;
      if (type == kContinuationMessage) {
        Fields m(data, size, name);
        const std::uint64_t address = m.take(a);
        const std::uint64_t length = m.take(l);
        const std::uint64_t chunk_at = file.offset_of(address, name);
        if (chunk_at > at.file_bytes || length > at.file_bytes - chunk_at) {
          damaged(name + " points to " + str(length) + " bytes at byte " + str(chunk_at) +
                  ", past the file's end (" + str(at.file_bytes) + " bytes)");
        }
        if (!visited.insert(chunk_at).second) {
          damaged(name + " leads back to the header chunk at byte " + str(chunk_at) + " (a cycle)");
        }
        if (chunks.size() >= kMaxHeaderChunks) {
          damaged("it has more than " + str(kMaxHeaderChunks) + " chunks");
        }
        if (v2) {
          // "OCHK", the messages, a checksum.
          const Bytes signature = file.read(chunk_at, std::min<std::uint64_t>(4, length), name);
          if (length < 8 || std::memcmp(signature.data(), "OCHK", 4) != 0) {
            damaged(name + " leads to " + str(length) + " bytes at byte " + str(chunk_at) +
                    " without the \"OCHK\" signature of a header chunk");
          }
          chunks.push_back({chunk_at + 4, length - 8});
        } else {
          chunks.push_back({chunk_at, length});
        }
      } else if (type == kAttributeMessage) {
        if (flags & kMessageShared) {
          unsupported("keeps " + name + " as a shared message, which gladius does not read");
        }
        check_attribute_message(data, size, at, name);
      } else if (v2 && type == kAttributeInfoMessage && !attribute_info) {
        // HDF5 reads the first, and only in a version-2 header.
        Fields m(data, size, name);
        const std::uint64_t version = m.take(1);
        const std::uint64_t info_flags = m.take(1);
        if (version != 0) unknown_version(name, version, "0");
        if (info_flags > 3) damaged(name + " has unknown flags " + str(info_flags));
        if (info_flags & 1) m.skip(2);  // the largest creation index
        dense_heap = m.take(a);
        dense_index = m.take(a);
        if (info_flags & 2) m.skip(a);  // the creation order index
        attribute_info = true;
      } else if (type == kSymbolTableMessage) {
        Fields m(data, size, name);
        const std::uint64_t btree = m.take(a);
        const std::uint64_t heap = m.take(a);
        if (symbol_table != nullptr && !symbol_table->present) *symbol_table = {true, btree, heap};
      } else {
        check_dataset_message(type, flags, data, size, name, file, dataset);
      }
      pos = data_at + size;
    }
  }
  check_dataset_parts(dataset);
  if (attribute_info && !file.undefined(dense_heap)) {
    check_dense_attributes(file, dense_heap, dense_index);
  }
}

// Bytes for a message: printable characters as they are, others as \xNN.
std::string escaped(const unsigned char* p, std::size_t n) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  for (std::size_t i = 0; i < n; ++i) {
    if (p[i] >= 0x20 && p[i] < 0x7f && p[i] != '"' && p[i] != '\\') {
      out += static_cast<char>(p[i]);
    } else {
      out += std::string("\\x") + kHex[p[i] >> 4] + kHex[p[i] & 0xf];
    }
  }
  return out;
}

// An old-style group's links, as listing the group walks them (H5Gget_info counts them through
// H5G__node_sumup, and a link is named by its offset into the local heap): a version-1 B-tree
// of group nodes whose leaves lead to symbol table nodes, each holding entries that name a
// link by its offset into the group's local heap. HDF5 1.10.8 reads a node by the size its K
// gives and trusts the counts and addresses in it: an address past the file's end made it
// copy from a null buffer (fuzz/regressions/fuzz_minari_reader/
// root-symbol-table-sibling-past-the-files-end.hdf5, a crash in H5G__node_sumup).
constexpr std::size_t kMaxSymbolTableDepth = 32;
constexpr std::uint64_t kHeapFreeNull = 1;  // H5HL_FREE_NULL: a local heap without free blocks

// The B-tree K values (a node holds at most 2K entries) the superblock records: the group
// nodes' (internal) and the symbol table nodes' (leaf). 0 where the superblock (version 2 and
// 3) keeps them elsewhere; then a node's entries are bounded by the file's bytes alone.
struct GroupNodeKs {
  std::uint64_t internal = 0, leaf = 0;
};
GroupNodeKs read_group_node_ks(FileBytes& file) {
  const Hdf5Addressing& at = file.addressing();
  const Bytes s =
      file.read(at.base, std::min<std::uint64_t>(20, at.file_bytes - at.base), "its superblock");
  if (s.size() < 20 || s[8] > 1) return {};
  const GroupNodeKs k{little_endian(s.data() + 18, 2), little_endian(s.data() + 16, 2)};
  if (k.internal == 0 || k.leaf == 0) {
    damaged("its superblock records a group node K of 0 (a node would hold no entries)");
  }
  return k;
}

// The local heap's data segment, where the links' names are.
Bytes read_local_heap(FileBytes& file, std::uint64_t address) {
  const Hdf5Addressing& at = file.addressing();
  const std::size_t a = at.address_bytes, l = at.length_bytes;
  const std::uint64_t start = file.offset_of(address, "its local heap");
  const std::string what = "its local heap (at byte " + str(start) + ")";
  const Bytes prefix = file.read(start, 8 + 2 * l + a, what);
  if (std::memcmp(prefix.data(), "HEAP", 4) != 0) {
    damaged(what + " lacks the \"HEAP\" signature");
  }
  if (prefix[4] != 0) unknown_version(what, prefix[4], "0");
  Fields f(prefix.data() + 8, prefix.size() - 8, what);
  const std::uint64_t size = f.take(l);
  const std::uint64_t free_list = f.take(l);
  const std::uint64_t data_at = file.offset_of(f.take(a), what + "'s data segment");
  const Bytes data = file.read(data_at, size, what + "'s data segment");
  // HDF5 follows the free list through the segment as it loads the heap: each block's offset
  // and size within it, and no block twice.
  std::set<std::uint64_t> free_blocks;
  for (std::uint64_t block = free_list; block != kHeapFreeNull;) {
    if (block > size || 2 * l > size - block) {
      damaged(what + " has a free block at offset " + str(block) + ", past its " + str(size) +
              "-byte data segment");
    }
    if (!free_blocks.insert(block).second) {
      damaged(what + " has a free list that leads back to offset " + str(block) + " (a cycle)");
    }
    const std::uint64_t next = little_endian(data.data() + block, l);
    const std::uint64_t bytes = little_endian(data.data() + block + l, l);
    if (bytes > size - block) {
      damaged(what + " has a free block of " + str(bytes) + " bytes at offset " + str(block) +
              ", past its " + str(size) + "-byte data segment");
    }
    block = next;
  }
  return data;
}

// A name at `offset` into the heap's data segment must lie in it, NUL-terminated.
void check_heap_name(const Bytes& heap, std::uint64_t offset, const std::string& what) {
  if (offset >= heap.size()) {
    damaged(what + " names a link by offset " + str(offset) + " into the local heap, past its " +
            str(heap.size()) + "-byte data segment");
  }
  if (std::memchr(heap.data() + offset, 0, heap.size() - offset) == nullptr) {
    damaged(what + " names a link at offset " + str(offset) +
            " into the local heap that is not NUL-terminated within it");
  }
}

// An address a node records must be one inside the file.
std::uint64_t node_address(FileBytes& file, std::uint64_t address, const std::string& what) {
  const std::uint64_t offset = file.offset_of(address, what);
  if (offset >= file.addressing().file_bytes) {
    damaged(what + " is at byte " + str(offset) + ", past the end of the file (" +
            str(file.addressing().file_bytes) + " bytes)");
  }
  return offset;
}

// The local heap is read when a name is first checked, so that a damaged B-tree node, what
// listing reads first, is named as such.
struct SymbolTableWalk {
  FileBytes& file;
  GroupNodeKs k;
  std::uint64_t heap_address;
  std::optional<Bytes> heap_data{};
  std::set<std::uint64_t> visited{};

  const Bytes& heap() {
    if (!heap_data) heap_data = read_local_heap(file, heap_address);
    return *heap_data;
  }
};

// A symbol table node: "SNOD", version 1, its symbols' count, then its entries.
void check_symbol_table_node(SymbolTableWalk& w, std::uint64_t start) {
  const Hdf5Addressing& at = w.file.addressing();
  const std::size_t a = at.address_bytes, l = at.length_bytes;
  const std::string what = "symbol table node at byte " + str(start);
  const std::uint64_t entry_bytes = l + a + 4 + 4 + 16;
  const Bytes prefix = w.file.read(start, 8, what);
  if (std::memcmp(prefix.data(), "SNOD", 4) != 0) {
    damaged(what + " has signature \"" + escaped(prefix.data(), 4) + "\", not \"SNOD\"");
  }
  if (prefix[4] != 1) unknown_version(what, prefix[4], "1");
  const std::uint64_t symbols = little_endian(prefix.data() + 6, 2);
  if (w.k.leaf != 0 && symbols > 2 * w.k.leaf) {
    damaged(what + " claims " + str(symbols) + " symbols where a node holds at most " +
            str(2 * w.k.leaf));
  }
  // HDF5 reads the node by the size its K gives.
  const std::uint64_t held = w.k.leaf != 0 ? 2 * w.k.leaf : symbols;
  const Bytes node = w.file.read(start, 8 + held * entry_bytes, what);
  Fields f(node.data() + 8, node.size() - 8, what);
  for (std::uint64_t i = 0; i < symbols; ++i) {
    const std::string entry = what + "'s entry " + str(i);
    check_heap_name(w.heap(), f.take(l), entry);
    const std::uint64_t header = f.take(a);
    const std::uint64_t cache = f.take(4);
    f.skip(4);
    if (cache > 2) damaged(entry + " has unknown cache type " + str(cache));
    // A soft link (cache type 2) has no object of its own.
    if (cache != 2 || !w.file.undefined(header)) {
      node_address(w.file, header, entry + "'s object header");
    }
    if (cache == 1) {  // the group's B-tree and heap, kept in the scratch pad
      node_address(w.file, f.take(a), entry + "'s cached B-tree");
      node_address(w.file, f.take(a), entry + "'s cached local heap");
      f.skip(16 - 2 * a);
    } else if (cache == 2) {  // a soft link's value, in the heap
      check_heap_name(w.heap(), f.take(4), entry + "'s soft link");
      f.skip(12);
    } else {
      f.skip(16);
    }
  }
}

// A group node of the B-tree at file offset `start`, expected at `level` (none for the root),
// and every node below it.
void check_group_btree_node(SymbolTableWalk& w, std::uint64_t start, std::size_t depth,
                            std::optional<std::uint64_t> level) {
  const Hdf5Addressing& at = w.file.addressing();
  const std::size_t a = at.address_bytes, l = at.length_bytes;
  const std::string what = "B-tree node at byte " + str(start);
  if (depth > kMaxSymbolTableDepth) {
    damaged("its B-tree is more than " + str(kMaxSymbolTableDepth) + " levels deep");
  }
  if (!w.visited.insert(start).second) damaged(what + " is reached twice (a node visited twice)");
  if (w.visited.size() > kMaxBtreeNodes) {
    damaged("it has more than " + str(kMaxBtreeNodes) + " nodes");
  }
  const std::size_t prefix_bytes = 8 + 2 * a;
  const Bytes prefix = w.file.read(start, prefix_bytes, what);
  if (std::memcmp(prefix.data(), "TREE", 4) != 0) {
    damaged(what + " has signature \"" + escaped(prefix.data(), 4) + "\", not \"TREE\"");
  }
  if (prefix[4] != 0) {
    damaged(what + " has node type " + str(prefix[4]) + ", not 0 (group nodes)");
  }
  const std::uint64_t node_level = prefix[5];
  if (level && node_level != *level) {
    damaged(what + " is of level " + str(node_level) + " below a node of level " + str(*level + 1));
  }
  const std::uint64_t entries = little_endian(prefix.data() + 6, 2);
  if (w.k.internal != 0 && entries > 2 * w.k.internal) {
    damaged(what + " claims " + str(entries) + " entries where a node holds at most " +
            str(2 * w.k.internal));
  }
  for (const auto& [offset, side] :
       {std::pair<std::size_t, const char*>{8, "left"}, {8 + a, "right"}}) {
    const std::uint64_t sibling = little_endian(prefix.data() + offset, a);
    if (!w.file.undefined(sibling)) node_address(w.file, sibling, what + "'s " + side + " sibling");
  }
  // HDF5 reads the node by the size its K gives: 2K + 1 keys (heap offsets) and 2K children.
  const std::uint64_t held = w.k.internal != 0 ? 2 * w.k.internal : entries;
  const Bytes node = w.file.read(start, prefix_bytes + (held + 1) * l + held * a, what);
  Fields f(node.data() + prefix_bytes, node.size() - prefix_bytes, what);
  std::vector<std::uint64_t> children;
  for (std::uint64_t i = 0; i < entries; ++i) {
    const std::uint64_t key = f.take(l);
    if (key >= w.heap().size()) {
      damaged(what + "'s key " + str(i) + " is offset " + str(key) +
              " into the local heap, past its " + str(w.heap().size()) + "-byte data segment");
    }
    children.push_back(node_address(w.file, f.take(a), what + "'s child " + str(i)));
  }
  const std::uint64_t last_key = f.take(l);
  if (last_key >= w.heap().size()) {
    damaged(what + "'s key " + str(entries) + " is offset " + str(last_key) +
            " into the local heap, past its " + str(w.heap().size()) + "-byte data segment");
  }
  for (const std::uint64_t child : children) {
    if (node_level > 0) {
      check_group_btree_node(w, child, depth + 1, node_level - 1);
    } else {
      if (!w.visited.insert(child).second) {
        damaged("symbol table node at byte " + str(child) +
                " is reached twice (a node visited "
                "twice)");
      }
      check_symbol_table_node(w, child);
    }
  }
}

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
    SymbolTableWalk walk{bytes, read_group_node_ks(bytes), table.heap};
    const std::uint64_t root = bytes.offset_of(table.btree, "its B-tree");
    if (root >= at.file_bytes) {
      damaged("its B-tree is at byte " + str(root) + ", past the end of the file (" +
              str(at.file_bytes) + " bytes)");
    }
    check_group_btree_node(walk, root, 0, std::nullopt);
    walk.heap();
    return "";
  } catch (const Refusal& r) {
    const std::string table_name = group_name + "'s symbol table";
    return r.damaged ? table_name + " is damaged: " + r.what : table_name + " " + r.what;
  }
}

}  // namespace gladius::data_detail
