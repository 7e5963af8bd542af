// The datatype and dataspace descriptions an attribute message or a dataset's header holds,
// parsed within their bytes as HDF5's decoder walks them.
#pragma once

#include <cstdint>

#include "host/data/hdf5_bytes.hpp"
#include "host/data/hdf5_object_header_check.hpp"

namespace gladius::data_detail {

// A datatype description, parsed as HDF5's decoder walks it; returns the type's size, the
// bytes of one value. Each size is checked to agree with what HDF5 later computes from the
// parts (an enum's base, an array's elements, a variable-length value's stored reference), so
// that buffers sized by the one are never filled by the other: HDF5 1.10.8 copies an enum's
// values by the enum's size into a buffer its decoder sized by the base's (H5T_copy, as opening
// a dataset does; fuzz/regressions/fuzz_minari_reader/dataset-enum-larger-than-its-base.hdf5).
// The type's class is left in `type_class_out` when given.
std::uint64_t parse_datatype(Fields& f, const Hdf5Addressing& at, int depth,
                             unsigned* type_class_out = nullptr);

// A dataspace description; returns how many values it holds, and leaves its rank in
// `rank_out` when given.
std::uint64_t parse_dataspace(Fields& f, const Hdf5Addressing& at,
                              std::uint64_t* rank_out = nullptr);

}  // namespace gladius::data_detail
