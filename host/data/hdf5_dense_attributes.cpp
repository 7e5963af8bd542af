// The dense attribute store (hdf5_dense_attributes.hpp): its B-trees, its heap, its attributes.
#include "host/data/hdf5_dense_attributes.hpp"

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstring>
#include <map>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "host/data/hdf5_attribute_message.hpp"
#include "host/data/hdf5_format.hpp"

namespace gladius::data_detail {
namespace {

bool power_of_two(std::uint64_t v) {
  return v != 0 && (v & (v - 1)) == 0;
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

}  // namespace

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

}  // namespace gladius::data_detail
