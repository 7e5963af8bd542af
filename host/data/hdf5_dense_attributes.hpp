// The dense attribute store of an object that keeps its attributes densely, walked as HDF5
// looks an attribute up in it: the version-2 B-tree indexing the attributes' names (and the
// heap's huge objects), and the fractal heap holding the attribute messages.
#pragma once

#include <cstdint>

#include "host/data/hdf5_bytes.hpp"

namespace gladius::data_detail {

// The dense attribute store an attribute info message names: every attribute its name index
// holds is checked as a message.
void check_dense_attributes(FileBytes& file, std::uint64_t heap_address,
                            std::uint64_t index_address);

}  // namespace gladius::data_detail
