// The HDF5 datatypes gladius reads and writes, recognised exactly before any data is read.
//
// A datatype comes from the file, so it can claim anything: a 1-byte enum over a 65-byte base
// type, an integer whose precision exceeds its size, a float with invented exponent fields.
// HDF5's converters trust those descriptions and write accordingly, so gladius reads only the
// types h5py and numpy write (compared field by field with H5Tequal) and refuses the rest.
#pragma once

#include <hdf5.h>

#include <string>

#include "host/data/hdf5_handle.hpp"

namespace gladius::data_detail {

// A dtype as numpy would name it ("float32", "int64", "bool", "string", ...), for messages
// that Python users recognise.
std::string hdf5_type_name(hid_t type);

// True for a standard two's-complement or unsigned integer of 1, 2, 4 or 8 bytes, either byte
// order (numpy's int8..int64, uint8..uint64).
bool is_standard_integer(hid_t type);

// True for IEEE binary32 or binary64, either byte order (numpy's float32 and float64).
bool is_standard_float(hid_t type);

// True for h5py's boolean: an enum of size 1 over a standard 1-byte integer whose two members
// are FALSE = 0 and TRUE = 1. Checks the base type before asking for member values, which
// HDF5 writes at the base type's size.
bool is_h5py_bool(hid_t type);

// h5py's boolean type, as `h5py` creates it for numpy bool arrays.
Hid make_h5py_bool_type();

}  // namespace gladius::data_detail
