// The reading the HDF5 pre-checks (hdf5_object_header_check.hpp) share: why a structure is
// refused (Refusal, thrown by damaged and unsupported and caught by the entry points), arithmetic
// on the sizes and addresses the file states, checked against overflow, little-endian fields
// read within a structure's bytes (Fields), and ranges read within the file (FileBytes).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "host/data/hdf5_object_header_check.hpp"
#include "host/data/little_endian.hpp"

namespace gladius::data_detail {

using Bytes = std::vector<unsigned char>;

// Why a structure cannot be handed to HDF5: damage, or a form gladius does not parse.
struct Refusal {
  bool damaged;
  std::string what;
};
[[noreturn]] void damaged(std::string what);
[[noreturn]] void unsupported(std::string what);
// A version HDF5 1.10 does not know: damage, or a format newer than it reads.
[[noreturn]] void unknown_version(const std::string& what, std::uint64_t version,
                                  const char* known);

std::string str(std::uint64_t v);

std::uint64_t checked_add(std::uint64_t a, std::uint64_t b, const std::string& what);

std::uint64_t checked_mul(std::uint64_t a, std::uint64_t b, const std::string& what);

unsigned log2_floor(std::uint64_t v);

// Bytes HDF5 takes to store values up to `max` (H5VM_limit_enc_size).
std::size_t bytes_to_encode(std::uint64_t max);

// Little-endian fields read in order from `size` bytes, each checked to lie within them.
class Fields {
 public:
  Fields(const unsigned char* data, std::size_t size, std::string what)
      : data_(data), size_(size), what_(std::move(what)) {}

  std::uint64_t take(std::size_t bytes) {
    need(bytes);
    const std::uint64_t v = little_endian(data_ + used_, bytes);
    used_ += bytes;
    return v;
  }
  void skip(std::uint64_t bytes) {
    need(bytes);
    used_ += static_cast<std::size_t>(bytes);
  }
  // The length of the NUL-terminated name that starts here; the NUL must lie within the bytes.
  std::size_t name_length(const char* of) {
    const void* nul = std::memchr(data_ + used_, 0, size_ - used_);
    if (nul == nullptr) damaged(what_ + ": " + of + " is not NUL-terminated within its bytes");
    return static_cast<std::size_t>(static_cast<const unsigned char*>(nul) - (data_ + used_));
  }
  std::size_t used() const { return used_; }
  const std::string& what() const { return what_; }

 private:
  void need(std::uint64_t bytes) const {
    if (bytes > size_ - used_) {
      damaged(what_ + " needs more than its " + str(size_) + " bytes (it is cut short)");
    }
  }
  const unsigned char* data_;
  std::size_t size_;
  std::size_t used_ = 0;
  std::string what_;
};

// The file, read in ranges that must lie within it.
class FileBytes {
 public:
  FileBytes(const std::filesystem::path& file, const Hdf5Addressing& at)
      : at_(at), in_(file, std::ios::binary) {
    if (!in_) unsupported("cannot be read");
  }

  const Hdf5Addressing& addressing() const { return at_; }

  bool undefined(std::uint64_t address) const {
    const std::size_t bits = 8 * at_.address_bytes;
    return address == (bits >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << bits) - 1);
  }

  // The file offset of `address`, which must be defined.
  std::uint64_t offset_of(std::uint64_t address, const std::string& what) const {
    if (undefined(address)) damaged(what + " has no address (it is recorded as undefined)");
    return checked_add(at_.base, address, what);
  }

  // The `size` bytes at file offset `offset`, all of which must lie in the file.
  Bytes read(std::uint64_t offset, std::uint64_t size, const std::string& what) {
    if (offset > at_.file_bytes || size > at_.file_bytes - offset) {
      damaged(what + " (" + str(size) + " bytes at byte " + str(offset) +
              ") runs past the file's end (" + str(at_.file_bytes) + " bytes)");
    }
    Bytes out(static_cast<std::size_t>(size));
    in_.clear();
    in_.seekg(static_cast<std::streamoff>(offset));
    if (!in_.read(reinterpret_cast<char*>(out.data()), static_cast<std::streamsize>(size))) {
      damaged(what + " (at byte " + str(offset) + ") cannot be read");
    }
    return out;
  }

 private:
  Hdf5Addressing at_;
  std::ifstream in_;
};

}  // namespace gladius::data_detail
