// An object header, parsed from the file's bytes before HDF5 looks an attribute up in it, such
// as the root group's, where Minari 0.4 keeps its spaces, or opens it as a dataset, such as an
// episode's arrays.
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
// Opening a dataset decodes the messages that describe it, trusted the same way: an enum larger
// than its base makes HDF5 copy the members' values by the enum's size out of a buffer sized by
// the base's (fuzz/regressions/fuzz_minari_reader/dataset-enum-larger-than-its-base.hdf5, a
// crash in H5T_copy), and a fill value, compact data or filter name is copied by the size or to
// the NUL the message states.
//
// gladius walks the same structures first, every chunk of the header, every attribute message
// and every dense attribute the name index holds, and every message a dataset's open decodes,
// and checks each against what it claims to hold, as GlobalHeapIndex does for the strings those
// attributes refer to.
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

// "" when opening the object whose header is at `address` (from the base), a dataset or a
// group, and looking up its attributes keeps HDF5 1.10's decoding within the bytes it reads;
// otherwise what is wrong, beginning with `header_name`. Beyond the attribute storage (as
// check_attribute_storage), each message opening a dataset decodes is parsed within its size:
// the dataspace (at most 32 dimensions), the datatype (compound members within the compound,
// an enum as large as its integer base, an array as large as its elements, nesting bounded),
// the fill value, the layout (compact data within the message, contiguous data and the chunk
// index within the file) and the filter pipeline; and they are compared (compact or contiguous
// storage holding the dataspace's values, chunks of the dataspace's rank and the datatype's
// size, a fill value of that size). External storage and virtual layouts are refused as forms
// gladius does not read, as are shared messages.
std::string check_object_header(const std::filesystem::path& file, const Hdf5Addressing& at,
                                std::uint64_t address, const std::string& header_name);

// "" when listing the group whose header is at `address` (from the base) keeps HDF5 1.10's
// decoding within the bytes it reads; otherwise what is wrong, beginning with `group_name`
// ("the root group"). The header is checked as by check_object_header; an old-style group's
// links, which its symbol table message leads to, are walked as listing them does: the
// version-1 B-tree (each node's signature, type, level and entry count within what a node
// holds, its keys inside the local heap, its siblings and children inside the file, no node
// reached twice, depth and node count bounded), each symbol table node (signature, version,
// symbol count, entries naming a NUL-terminated name in the local heap and an object inside
// the file) and the local heap itself (signature, version, data segment and free list within
// the file). A new-style group's links (link messages, or a fractal heap a link info message
// names) are not walked beyond its header's messages.
std::string check_group_symbol_table(const std::filesystem::path& file, const Hdf5Addressing& at,
                                     std::uint64_t address, const std::string& group_name);

}  // namespace gladius::data_detail
