// A pre-check of the file's global heap collections, which hold variable-length data such as
// the string attributes Minari 0.4 keeps its spaces in.
//
// HDF5 1.10.8 (Debian 12's libhdf5-103) decodes a collection by walking its objects, each
// `need` bytes long; an object with index 0 and size 0 makes `need` 0 and the walk never ends
// (later HDF5 releases refuse such a collection). It also takes each object's size as stored,
// so reading an object that reaches past its collection copies from beyond the buffer. Both
// happen inside H5Aread, where nothing can interrupt them, so gladius walks every collection
// of the file the same way first.

#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace gladius::data_detail {

// "" when every global heap collection in `file` (each found by its "GCOL" signature) can be
// walked to its end with every object inside it, otherwise where and what is wrong.
// `file_bytes` is the file's size.
std::string find_damaged_global_heap(const std::filesystem::path& file, std::uintmax_t file_bytes);

}  // namespace gladius::data_detail
