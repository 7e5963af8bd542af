// The messages opening a dataset decodes (dataspace, datatype, fill value, layout, filter
// pipeline), each checked within its bytes as HDF5 decodes it, and then against one another.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "host/data/hdf5_bytes.hpp"

namespace gladius::data_detail {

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

// One message of a dataset's header, checked and its facts kept in `parts`.
void check_dataset_message(unsigned type, unsigned flags, const unsigned char* data,
                           std::size_t size, const std::string& name, FileBytes& file,
                           DatasetParts& parts);

// The messages of one dataset, compared: HDF5 1.10.8 reads data by what the dataspace and
// datatype state from storage whose size the layout states, and fills a dataset without
// storage with a fill value of the datatype's size.
void check_dataset_parts(const DatasetParts& p);

}  // namespace gladius::data_detail
