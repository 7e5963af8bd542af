// An old-style group's symbol table (hdf5_group_symbol_table.hpp), walked.
#include "host/data/hdf5_group_symbol_table.hpp"

#include <cstddef>
#include <cstring>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "host/data/hdf5_format.hpp"

namespace gladius::data_detail {
namespace {

constexpr std::size_t kMaxSymbolTableDepth = 32;
constexpr std::uint64_t kHeapFreeNull = 1;  // H5HL_FREE_NULL: a local heap without free blocks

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

}  // namespace

void check_symbol_table(FileBytes& file, std::uint64_t btree_address, std::uint64_t heap_address) {
  const Hdf5Addressing& at = file.addressing();
  SymbolTableWalk walk{file, read_group_node_ks(file), heap_address};
  const std::uint64_t root = file.offset_of(btree_address, "its B-tree");
  if (root >= at.file_bytes) {
    damaged("its B-tree is at byte " + str(root) + ", past the end of the file (" +
            str(at.file_bytes) + " bytes)");
  }
  check_group_btree_node(walk, root, 0, std::nullopt);
  walk.heap();
}

}  // namespace gladius::data_detail
