#include "host/data/hdf5_global_heap.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

namespace gladius::data_detail {
namespace {

// The collection layout of the HDF5 file format, version 1 (the only one): "GCOL", version,
// 3 reserved bytes, an 8-byte collection size (files with 8-byte lengths, h5py's and
// HDF5's default), then objects of a 16-byte header (2-byte index, 2-byte reference count,
// 4 reserved bytes, 8-byte size) and their data padded to 8 bytes.
constexpr std::string_view kSignature = "GCOL";
constexpr std::uint64_t kHeaderBytes = 16;
constexpr std::uint64_t kObjectHeaderBytes = 16;

std::uint64_t little_endian(const unsigned char* p, int bytes) {
  std::uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

// Walks the collection at `offset` as HDF5 1.10.8's H5HG__cache_heap_deserialize does;
// returns "" when the walk ends.
std::string walk(std::ifstream& in, std::uint64_t offset, std::uint64_t file_bytes) {
  std::array<unsigned char, kHeaderBytes> header{};
  in.clear();
  in.seekg(static_cast<std::streamoff>(offset));
  if (!in.read(reinterpret_cast<char*>(header.data()), header.size())) return "";
  if (header[4] != 1) return "";  // not a version-1 collection: HDF5 refuses it itself
  const std::uint64_t size = little_endian(header.data() + 8, 8);
  // HDF5 reads `size` bytes; what lies past the file's end it cannot read and refuses.
  const std::uint64_t end = std::min(size, file_bytes - offset);
  for (std::uint64_t p = kHeaderBytes; p < end;) {
    if (p + kObjectHeaderBytes > end) break;  // too small for an object: free space
    std::array<unsigned char, kObjectHeaderBytes> object{};
    in.clear();
    in.seekg(static_cast<std::streamoff>(offset + p));
    if (!in.read(reinterpret_cast<char*>(object.data()), object.size())) break;
    const std::uint64_t index = little_endian(object.data(), 2);
    const std::uint64_t object_size = little_endian(object.data() + 8, 8);
    // Index 0 is the collection's free space, whose size counts its header; others are
    // header plus data padded to 8 bytes, computed modulo 2^64 as HDF5 does.
    const std::uint64_t need =
        index > 0 ? kObjectHeaderBytes + ((object_size + 7) & ~std::uint64_t{7}) : object_size;
    const std::string object_name = "the global heap collection at byte " + std::to_string(offset) +
                                    " holds an object (index " + std::to_string(index) + ", size " +
                                    std::to_string(object_size) + ") that ";
    if (need == 0 || p + need <= p) {
      return object_name + "HDF5 1.10 would read forever; the file is damaged";
    }
    // HDF5 copies an object's whole stored size out of the collection when a string is read:
    // an object reaching past the collection's end would be copied from beyond its buffer.
    if (index > 0 && (object_size > end - p - kObjectHeaderBytes || need > end - p)) {
      return object_name + "reaches past the collection's end; the file is damaged";
    }
    p += need;
  }
  return "";
}

}  // namespace

std::string find_damaged_global_heap(const std::filesystem::path& file, std::uintmax_t file_bytes) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return "";  // the caller has checked the file; HDF5 reports what it cannot read
  constexpr std::size_t kBlock = std::size_t{1} << 20;
  std::vector<char> block(kBlock + kSignature.size() - 1);
  std::vector<std::uint64_t> found;
  std::uint64_t base = 0;   // file offset of block[0]
  std::size_t carried = 0;  // bytes kept from the previous block, for signatures across blocks
  while (true) {
    in.read(block.data() + carried, static_cast<std::streamsize>(kBlock));
    const std::size_t filled = carried + static_cast<std::size_t>(in.gcount());
    if (filled < kSignature.size()) break;
    const std::string_view text(block.data(), filled);
    for (std::size_t at = text.find(kSignature); at != std::string_view::npos;
         at = text.find(kSignature, at + 1)) {
      found.push_back(base + at);
    }
    if (!in) break;
    carried = kSignature.size() - 1;
    std::memmove(block.data(), block.data() + filled - carried, carried);
    base += filled - carried;
  }
  for (std::uint64_t offset : found) {
    if (std::string problem = walk(in, offset, file_bytes); !problem.empty()) return problem;
  }
  return "";
}

}  // namespace gladius::data_detail
