// The stored form of a variable-length value: its length and where in the global heap its
// bytes are, read without following it (which is what HDF5's own read of it would do).
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <optional>

namespace gladius::data_detail {

struct VlenReference {
  std::uint64_t length = 0;      // elements (bytes, for a string)
  std::uint64_t collection = 0;  // address of the global heap collection, from the base
  std::uint64_t index = 0;       // of the object in the collection
};

// The reference of a one-element variable-length string attribute of a file whose addresses
// take `address_bytes` bytes. It is read through H5Aread into an opaque type by a conversion
// registered for the call that keeps the stored bytes as they are. nullopt when HDF5 does not
// hand them over.
std::optional<VlenReference> read_vlen_reference(hid_t attribute, std::size_t address_bytes);

}  // namespace gladius::data_detail
