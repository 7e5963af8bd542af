#include "host/data/hdf5_global_heap.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "host/data/little_endian.hpp"

namespace gladius::data_detail {
namespace {

// The collection layout of the HDF5 file format, version 1 (the only one): "GCOL", version,
// 3 reserved bytes, the collection's size, then objects of a header (2-byte index, 2-byte
// reference count, 4 reserved bytes, the object's size) and their data padded to 8 bytes.
// Sizes take the file's "size of lengths" bytes.
constexpr std::string_view kSignature = "GCOL";
constexpr std::uint64_t kMinCollectionBytes = 4096;

std::vector<std::uint64_t> find_signatures(std::ifstream& in) {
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
  return found;
}

}  // namespace

GlobalHeapIndex::GlobalHeapIndex(const std::filesystem::path& file, std::uintmax_t file_bytes,
                                 std::size_t length_bytes) {
  if (length_bytes < 2 || length_bytes > 8) {
    problem_ = "declares " + std::to_string(length_bytes) +
               "-byte lengths; HDF5 files use 2 to 8 (the superblock is damaged)";
    return;
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) return;  // the caller has checked the file; HDF5 reports what it cannot read
  const std::uint64_t header_bytes = 8 + length_bytes;  // of a collection and of an object
  for (const std::uint64_t offset : find_signatures(in)) {
    std::vector<unsigned char> header(header_bytes);
    in.clear();
    in.seekg(static_cast<std::streamoff>(offset));
    if (!in.read(reinterpret_cast<char*>(header.data()),
                 static_cast<std::streamsize>(header_bytes)) ||
        header[4] != 1) {
      continue;  // no version-1 collection here: the bytes are data that spell "GCOL"
    }
    const std::string where = "the global heap collection at byte " + std::to_string(offset);
    const std::uint64_t size = little_endian(header.data() + 8, length_bytes);
    // The format makes every collection at least 4 KiB (HDF5 writes no smaller one).
    if (size < kMinCollectionBytes) {
      problem_ = where + " claims " + std::to_string(size) +
                 " bytes, less than the format's 4096; the file is damaged";
      return;
    }
    // HDF5 reads `size` bytes; what lies past the file's end it cannot read and refuses.
    const std::uint64_t end = std::min<std::uint64_t>(size, file_bytes - offset);
    auto& objects = sizes_[offset];
    for (std::uint64_t p = header_bytes; p + header_bytes <= end;) {
      std::vector<unsigned char> object(header_bytes);
      in.clear();
      in.seekg(static_cast<std::streamoff>(offset + p));
      if (!in.read(reinterpret_cast<char*>(object.data()),
                   static_cast<std::streamsize>(header_bytes))) {
        break;
      }
      const std::uint64_t index = little_endian(object.data(), 2);
      const std::uint64_t object_size = little_endian(object.data() + 8, length_bytes);
      // Index 0 is the collection's free space, whose size counts its header; others are
      // header plus data padded to 8 bytes, computed modulo 2^64 as HDF5 does.
      const std::uint64_t need =
          index > 0 ? header_bytes + ((object_size + 7) & ~std::uint64_t{7}) : object_size;
      const std::string object_name = where + " holds an object (index " + std::to_string(index) +
                                      ", size " + std::to_string(object_size) + ") that ";
      if (need == 0 || p + need <= p) {
        problem_ = object_name + "HDF5 1.10 would read forever; the file is damaged";
        return;
      }
      if (index > 0 && (object_size > end - p - header_bytes || need > end - p)) {
        problem_ = object_name + "reaches past the collection's end; the file is damaged";
        return;
      }
      if (index > 0) objects[index] = object_size;
      p += need;  // a free-space object ends the walk when it covers the rest
    }
  }
}

std::string GlobalHeapIndex::check_reference(std::uint64_t collection, std::uint64_t index,
                                             std::uint64_t bytes) const {
  if (bytes == 0) return "";
  const auto heap = sizes_.find(collection);
  if (heap == sizes_.end()) {
    return "refers to a global heap collection at byte " + std::to_string(collection) +
           " that the file does not hold";
  }
  const auto object = heap->second.find(index);
  if (object == heap->second.end()) {
    return "refers to object " + std::to_string(index) + " of the global heap collection at byte " +
           std::to_string(collection) + ", which it does not hold";
  }
  if (object->second != bytes) {
    return "records " + std::to_string(bytes) + " bytes but its global heap object holds " +
           std::to_string(object->second) + " (HDF5 1.10 would overrun its buffer)";
  }
  return "";
}

}  // namespace gladius::data_detail
