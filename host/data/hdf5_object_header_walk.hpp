// An object header walked as HDF5 reads it: every chunk, through its continuation messages,
// and every message in them, each handed to the check for its kind.
#pragma once

#include <cstdint>

#include "host/data/hdf5_bytes.hpp"

namespace gladius::data_detail {

// Where an old-style group keeps its links: its symbol table message, the first in its header.
struct SymbolTableMessage {
  bool present = false;
  std::uint64_t btree = 0, heap = 0;  // addresses, from the base
};

// Every chunk of the object header at file offset `start` and every message in them; the
// attribute messages are checked, and the dense store an attribute info message names, and the
// messages opening a dataset decodes, each alone and against the others. A symbol table
// message is left in `symbol_table` when given.
void check_header(FileBytes& file, std::uint64_t start, SymbolTableMessage* symbol_table = nullptr);

}  // namespace gladius::data_detail
