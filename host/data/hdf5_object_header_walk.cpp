// An object header walked (hdf5_object_header_walk.hpp), each message dispatched to its check.
#include "host/data/hdf5_object_header_walk.hpp"

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <set>
#include <string>
#include <vector>

#include "host/data/hdf5_attribute_message.hpp"
#include "host/data/hdf5_dataset_messages.hpp"
#include "host/data/hdf5_dense_attributes.hpp"
#include "host/data/hdf5_format.hpp"

namespace gladius::data_detail {
namespace {

std::string message_name(unsigned type, std::size_t index) {
  switch (type) {
    case kDataspaceMessage:
      return "dataspace message " + str(index);
    case kDatatypeMessage:
      return "datatype message " + str(index);
    case kOldFillValueMessage:
      return "fill value message " + str(index);
    case kFillValueMessage:
      return "fill value message " + str(index);
    case kLayoutMessage:
      return "layout message " + str(index);
    case kFilterPipelineMessage:
      return "filter pipeline message " + str(index);
    case kExternalFilesMessage:
      return "external file list message " + str(index);
    case kAttributeMessage:
      return "attribute message " + str(index);
    case kContinuationMessage:
      return "continuation message " + str(index);
    case kAttributeInfoMessage:
      return "attribute info message " + str(index);
    default:
      return "message " + str(index) + " (type " + str(type) + ")";
  }
}

}  // namespace

void check_header(FileBytes& file, std::uint64_t start, SymbolTableMessage* symbol_table) {
  const Hdf5Addressing& at = file.addressing();
  const std::size_t a = at.address_bytes, l = at.length_bytes;
  if (start >= at.file_bytes) damaged("it begins past the file's end");
  const Bytes prefix = file.read(start, std::min<std::uint64_t>(64, at.file_bytes - start), "it");
  Fields p(prefix.data(), prefix.size(), "its prefix");
  struct Chunk {
    std::uint64_t messages_at, messages_bytes;
  };
  std::vector<Chunk> chunks;
  bool v2 = false;
  std::size_t message_header = 8;
  if (prefix[0] == 1) {
    p.skip(2);
    p.skip(2 + 4);  // message count, reference count
    const std::uint64_t size = p.take(4);
    chunks.push_back({start + 16, size});
  } else if (prefix.size() >= 4 && std::memcmp(prefix.data(), "OHDR", 4) == 0) {
    v2 = true;
    p.skip(4);
    const std::uint64_t version = p.take(1);
    const std::uint64_t flags = p.take(1);
    if (version != 2) unknown_version("an \"OHDR\" prefix", version, "2");
    if (flags & ~std::uint64_t{0x3f}) damaged("it has unknown flags " + str(flags));
    if (flags & 0x20) p.skip(16);  // access, modification, change and birth times
    if (flags & 0x10) p.skip(4);   // attribute storage phase change values
    const std::uint64_t size = p.take(std::size_t{1} << (flags & 3));
    message_header = 4 + ((flags & 0x04) ? 2 : 0);  // creation order, when tracked
    // The chunk ends with a checksum, which HDF5 reads too.
    const std::uint64_t messages_at = start + p.used();
    if (checked_add(size, 4, "its first chunk") > at.file_bytes - messages_at) {
      damaged("its first chunk (" + str(size) + " bytes of messages at byte " + str(messages_at) +
              ") runs past the file's end (" + str(at.file_bytes) + " bytes)");
    }
    chunks.push_back({messages_at, size});
  } else {
    damaged("it has neither version 1 nor the \"OHDR\" signature of version 2 (byte 0 is " +
            str(prefix[0]) + ")");
  }
  std::set<std::uint64_t> visited{start, chunks[0].messages_at};
  std::uint64_t dense_heap = 0, dense_index = 0;
  bool attribute_info = false;
  DatasetParts dataset;
  std::size_t index = 0;
  for (std::size_t c = 0; c < chunks.size(); ++c) {
    const std::string chunk_name = "its header chunk " + str(c);
    const Bytes bytes = file.read(chunks[c].messages_at, chunks[c].messages_bytes, chunk_name);
    if (!bytes.empty() && bytes.size() < message_header) {
      damaged(chunk_name + " holds " + str(bytes.size()) + " bytes, less than one message header");
    }
    for (std::size_t pos = 0; bytes.size() - pos >= message_header; ++index) {
      const unsigned char* h = bytes.data() + pos;
      const unsigned type = v2 ? h[0] : unsigned(little_endian(h, 2));
      const std::size_t size = static_cast<std::size_t>(little_endian(h + (v2 ? 1 : 2), 2));
      const unsigned flags = v2 ? h[3] : h[4];
      const std::size_t data_at = pos + message_header;
      const std::string name = message_name(type, index);
      if (size > bytes.size() - data_at) {
        damaged(name + " claims " + str(size) + " bytes but its header chunk has " +
                str(bytes.size() - data_at) + " left");
      }
      if (!v2 && size % 8 != 0) {
        damaged(name + " claims " + str(size) + " bytes, not a multiple of 8");
      }
      const unsigned char* data = bytes.data() + data_at;
      if (type == kContinuationMessage) {
        Fields m(data, size, name);
        const std::uint64_t address = m.take(a);
        const std::uint64_t length = m.take(l);
        const std::uint64_t chunk_at = file.offset_of(address, name);
        if (chunk_at > at.file_bytes || length > at.file_bytes - chunk_at) {
          damaged(name + " points to " + str(length) + " bytes at byte " + str(chunk_at) +
                  ", past the file's end (" + str(at.file_bytes) + " bytes)");
        }
        if (!visited.insert(chunk_at).second) {
          damaged(name + " leads back to the header chunk at byte " + str(chunk_at) + " (a cycle)");
        }
        if (chunks.size() >= kMaxHeaderChunks) {
          damaged("it has more than " + str(kMaxHeaderChunks) + " chunks");
        }
        if (v2) {
          // "OCHK", the messages, a checksum.
          const Bytes signature = file.read(chunk_at, std::min<std::uint64_t>(4, length), name);
          if (length < 8 || std::memcmp(signature.data(), "OCHK", 4) != 0) {
            damaged(name + " leads to " + str(length) + " bytes at byte " + str(chunk_at) +
                    " without the \"OCHK\" signature of a header chunk");
          }
          chunks.push_back({chunk_at + 4, length - 8});
        } else {
          chunks.push_back({chunk_at, length});
        }
      } else if (type == kAttributeMessage) {
        if (flags & kMessageShared) {
          unsupported("keeps " + name + " as a shared message, which gladius does not read");
        }
        check_attribute_message(data, size, at, name);
      } else if (v2 && type == kAttributeInfoMessage && !attribute_info) {
        // HDF5 reads the first, and only in a version-2 header.
        Fields m(data, size, name);
        const std::uint64_t version = m.take(1);
        const std::uint64_t info_flags = m.take(1);
        if (version != 0) unknown_version(name, version, "0");
        if (info_flags > 3) damaged(name + " has unknown flags " + str(info_flags));
        if (info_flags & 1) m.skip(2);  // the largest creation index
        dense_heap = m.take(a);
        dense_index = m.take(a);
        if (info_flags & 2) m.skip(a);  // the creation order index
        attribute_info = true;
      } else if (type == kSymbolTableMessage) {
        Fields m(data, size, name);
        const std::uint64_t btree = m.take(a);
        const std::uint64_t heap = m.take(a);
        if (symbol_table != nullptr && !symbol_table->present) *symbol_table = {true, btree, heap};
      } else {
        check_dataset_message(type, flags, data, size, name, file, dataset);
      }
      pos = data_at + size;
    }
  }
  check_dataset_parts(dataset);
  if (attribute_info && !file.undefined(dense_heap)) {
    check_dense_attributes(file, dense_heap, dense_index);
  }
}

}  // namespace gladius::data_detail
