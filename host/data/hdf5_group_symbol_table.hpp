// An old-style group's symbol table, which its symbol table message leads to, walked as
// listing the group walks it: the version-1 B-tree of group nodes, the symbol table nodes and
// the local heap naming the links.
#pragma once

#include <cstdint>

#include "host/data/hdf5_bytes.hpp"

namespace gladius::data_detail {

// An old-style group's links, as listing the group walks them (H5Gget_info counts them through
// H5G__node_sumup, and a link is named by its offset into the local heap): a version-1 B-tree
// of group nodes whose leaves lead to symbol table nodes, each holding entries that name a
// link by its offset into the group's local heap. HDF5 1.10.8 reads a node by the size its K
// gives and trusts the counts and addresses in it: an address past the file's end made it
// copy from a null buffer (fuzz/regressions/fuzz_minari_reader/
// root-symbol-table-sibling-past-the-files-end.hdf5, a crash in H5G__node_sumup).
//
// Walks the B-tree at `btree_address` and the local heap at `heap_address` (from the base), as
// a group's symbol table message records them, the same way first.
void check_symbol_table(FileBytes& file, std::uint64_t btree_address, std::uint64_t heap_address);

}  // namespace gladius::data_detail
