// The codes and bounds the HDF5 pre-checks (hdf5_object_header_check.hpp) read the file's
// structures by: message types and flags, B-tree types, the format's limits, and the bounds the
// checks set on structures that could be followed forever.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

namespace gladius::data_detail {

// Layouts of the HDF5 file format (superblock versions 0 to 3, object header versions 1 and 2,
// fractal heap and v2 B-tree version 0), as HDF5 1.10 reads them. All fields little-endian.
inline constexpr std::string_view kSuperblockSignature = "\x89HDF\r\n\x1a\n";
inline constexpr unsigned kDataspaceMessage = 0x01;
inline constexpr unsigned kDatatypeMessage = 0x03;
inline constexpr unsigned kOldFillValueMessage = 0x04;
inline constexpr unsigned kFillValueMessage = 0x05;
inline constexpr unsigned kExternalFilesMessage = 0x07;
inline constexpr unsigned kLayoutMessage = 0x08;
inline constexpr unsigned kFilterPipelineMessage = 0x0B;
inline constexpr unsigned kAttributeMessage = 0x0C;
inline constexpr unsigned kContinuationMessage = 0x10;
inline constexpr unsigned kAttributeInfoMessage = 0x15;
inline constexpr unsigned kSymbolTableMessage = 0x11;
// A message flag: the data is a reference elsewhere.
inline constexpr unsigned kMessageShared = 0x02;
inline constexpr unsigned kHugeObjectIndex = 1;  // v2 B-tree types: a fractal heap's huge objects,
inline constexpr unsigned kDenseNameIndex = 8;   // and the attribute names of a dense store
inline constexpr std::size_t kNameRecordBytes = 17;  // heap ID 8, flags 1, creation order 4, hash 4
inline constexpr std::size_t kHeapIdBytes = 8;
inline constexpr std::size_t kMaxRank = 32;     // H5S_MAX_RANK
inline constexpr std::size_t kMaxFilters = 32;  // H5Z_MAX_NFILTERS
inline constexpr unsigned kFixedPointClass = 0;

// Bounds on structures that could otherwise be followed forever: far above what any writer
// produces (a root group's header holds a few chunks; datatypes nest a few levels).
inline constexpr std::size_t kMaxHeaderChunks = 1024;
inline constexpr int kMaxTypeNesting = 32;
inline constexpr unsigned kMaxBtreeDepth = 16;
inline constexpr std::size_t kMaxBtreeNodes = std::size_t{1} << 16;
inline constexpr std::uint64_t kMaxDirectBlockBytes = std::uint64_t{1} << 31;

}  // namespace gladius::data_detail
