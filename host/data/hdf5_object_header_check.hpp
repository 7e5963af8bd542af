// An object header's attribute storage, parsed from the file's bytes before HDF5 looks an
// attribute up in it, such as the root group's, where Minari 0.4 keeps its spaces.
//
// HDF5 1.10.8 (Debian 12's libhdf5-103) finds an attribute by decoding attribute messages:
// every one in the object's header, or for an object that keeps its attributes densely, those
// in its fractal heap that its name index leads to. It trusts the sizes a message states: a
// name, datatype or dataspace larger than the message, or a value longer than what is left of
// it, makes it copy from past the buffer it read (far enough out of bounds to crash;
// fuzz/regressions/fuzz_minari_reader/attribute-message-past-header.hdf5 is such a group), and
// some datatypes it decodes further than their stated size (an enum whose base claims more
// bytes than the enum makes it copy the members' values from past the message). The heap and index
// that lead to dense attributes it trusts too: a record count above what a node can hold, or a heap
// block whose recorded offset is not its own, sends it outside the node or block it read.
//
// gladius walks the same structures first, every chunk of the header, every attribute message
// and every dense attribute the name index holds, and checks each against what it claims to
// hold, as GlobalHeapIndex does for the strings those attributes refer to.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

namespace gladius::data_detail {

// How an HDF5 file addresses its metadata, as HDF5 read it from the superblock.
struct Hdf5Addressing {
  std::uintmax_t file_bytes = 0;
  std::uint64_t base = 0;         // file offset addresses count from (the user block's size)
  std::size_t address_bytes = 8;  // the superblock's "size of offsets"
  std::size_t length_bytes = 8;   // the superblock's "size of lengths"
};

// "" with the address (from the base) of the root group's object header stored in `address`,
// as the superblock at the base records it; otherwise what is wrong with the superblock.
std::string find_root_object_header(const std::filesystem::path& file, const Hdf5Addressing& at,
                                    std::uint64_t& address);

// "" when looking up an attribute of the object whose header is at `address` (from the base)
// keeps HDF5 1.10's decoding within the bytes it reads; otherwise what is wrong, beginning with
// `header_name` ("the root group's object header"). Attributes kept in forms gladius does not
// parse (shared messages, shared datatypes or dataspaces, a filtered heap) are refused as such,
// as are versions HDF5 1.10 does not read.
std::string check_attribute_storage(const std::filesystem::path& file, const Hdf5Addressing& at,
                                    std::uint64_t address, const std::string& header_name);

}  // namespace gladius::data_detail
