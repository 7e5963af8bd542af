// The messages opening a dataset decodes (hdf5_dataset_messages.hpp), checked.
#include "host/data/hdf5_dataset_messages.hpp"

#include "host/data/hdf5_datatype_dataspace.hpp"
#include "host/data/hdf5_format.hpp"

namespace gladius::data_detail {
namespace {

// A dataset message (dataspace, datatype, fill value, layout, filter pipeline) is not parsed
// when shared: its data would be a reference to the message kept elsewhere.
void refuse_shared(unsigned flags, const std::string& name) {
  if (flags & kMessageShared) {
    unsupported("keeps " + name + " in another object (shared), which gladius does not read");
  }
}

// A fill value message: HDF5 1.10.8 copies as many bytes as its size field states.
void check_fill_value(Fields& m, unsigned type, DatasetParts& parts) {
  std::uint64_t bytes = 0;
  if (type == kOldFillValueMessage) {
    bytes = m.take(4);
  } else {
    const std::uint64_t version = m.take(1);
    if (version < 1 || version > 3) unknown_version(m.what(), version, "1 to 3");
    bool defined = false;
    if (version < 3) {
      m.skip(2);  // when space is allocated, when the fill value is written
      defined = m.take(1) != 0;
    } else {
      const std::uint64_t flags = m.take(1);
      if (flags & ~std::uint64_t{0x3f}) damaged(m.what() + " has unknown flags " + str(flags));
      defined = (flags & 0x20) != 0;  // "has a value"; 0x10 marks it undefined
    }
    if (defined) bytes = m.take(4);
  }
  m.skip(bytes);
  // HDF5 prefers the new message to the old when a header holds both.
  if (!parts.has_fill || (type == kFillValueMessage && parts.fill_is_old)) {
    parts.has_fill = true;
    parts.fill_is_old = type == kOldFillValueMessage;
    parts.fill_name = m.what();
    parts.fill_bytes = bytes;
  }
}

// A layout message (versions 1 to 4): compact data must lie within it, and the storage it
// addresses within the file. The chunk index itself is left to HDF5, which checks the
// signatures and checksums of its nodes.
void check_layout(Fields& m, FileBytes& file, DatasetParts& parts) {
  const Hdf5Addressing& at = file.addressing();
  const std::uint64_t version = m.take(1);
  if (version < 1 || version > 4) unknown_version(m.what(), version, "1 to 4");
  std::uint64_t layout_class = 0, address = 0, stored = 0, chunk_dims = 0, element = 0;
  bool has_address = false;
  bool sized = true;  // contiguous storage states its size
  // Chunk dimensions: the dataspace's rank of them, then the element's size.
  auto check_chunk_dims = [&](std::uint64_t dims) {
    if (dims < 2 || dims > kMaxRank + 1) {
      damaged(m.what() + " gives chunks " + str(dims) + " dimensions (2 to 33, the last the " +
              "element's size)");
    }
  };
  if (version < 3) {
    chunk_dims = m.take(1);
    layout_class = m.take(1);
    m.skip(5);
    if (layout_class > 2) damaged(m.what() + " is of unknown class " + str(layout_class));
    if (chunk_dims == 0 || chunk_dims > kMaxRank + 1) {
      damaged(m.what() + " is of " + str(chunk_dims) + " dimensions (1 to 33)");
    }
    if (layout_class != 0) {
      address = m.take(at.address_bytes);
      has_address = true;
    }
    // The dimensions (a chunk's with the element's size last, which only versions 3 and 4 are
    // checked for); how much contiguous data these versions hold is left to HDF5, which
    // computes it from them.
    m.skip(4 * chunk_dims);
    sized = false;
    if (layout_class == 0) {
      stored = m.take(4);
      m.skip(stored);
    }
    if (layout_class == 2) {
      check_chunk_dims(chunk_dims);
    } else {
      chunk_dims = 0;
    }
  } else {
    layout_class = m.take(1);
    switch (layout_class) {
      case 0:  // compact: the data, in the message
        stored = m.take(2);
        m.skip(stored);
        break;
      case 1:  // contiguous: where the data is, and its size
        address = m.take(at.address_bytes);
        stored = m.take(at.length_bytes);
        has_address = true;
        break;
      case 2: {  // chunked
        std::size_t dim_bytes = 4;
        std::uint64_t flags = 0;
        if (version == 4) {
          flags = m.take(1);
          if (flags & ~std::uint64_t{3}) {
            damaged(m.what() + " has unknown chunk flags " + str(flags));
          }
        }
        chunk_dims = m.take(1);
        check_chunk_dims(chunk_dims);
        if (version == 3) {
          address = m.take(at.address_bytes);
          has_address = true;
        } else {
          dim_bytes = static_cast<std::size_t>(m.take(1));
          if (dim_bytes == 0 || dim_bytes > 8) {
            damaged(m.what() + " encodes chunk dimensions in " + str(dim_bytes) +
                    " bytes (1 to 8)");
          }
        }
        for (std::uint64_t d = 0; d < chunk_dims; ++d) {
          element = m.take(dim_bytes);
          if (element == 0) damaged(m.what() + " has a chunk dimension of 0");
        }
        if (version == 4) {
          const std::uint64_t index = m.take(1);
          switch (index) {
            case 1:                                        // a single chunk
              if (flags & 2) m.skip(at.length_bytes + 4);  // its filtered size and filter mask
              break;
            case 2:  // implicit
              break;
            case 3:  // fixed array: page bits
              m.skip(1);
              break;
            case 4:  // extensible array: five parameters
              m.skip(5);
              break;
            case 5:  // v2 B-tree: node size, split and merge percentages
              m.skip(6);
              break;
            default:
              damaged(m.what() + " names an unknown chunk index type " + str(index));
          }
          address = m.take(at.address_bytes);
          has_address = true;
        }
        break;
      }
      case 3:
        unsupported("keeps " + m.what() + " as a virtual dataset (data in other datasets or " +
                    "files), which gladius does not read");
      default:
        damaged(m.what() + " is of unknown class " + str(layout_class));
    }
  }
  const bool allocated = has_address && !file.undefined(address);
  if (allocated) {
    const std::uint64_t offset = file.offset_of(address, m.what());
    // A chunk index is read from where it begins; contiguous data for its whole size.
    const std::uint64_t extent = layout_class == 1 && sized ? stored : 1;
    if (offset > at.file_bytes || extent > at.file_bytes - offset) {
      damaged(m.what() + " places " +
              (layout_class != 1 ? std::string("its chunk index")
               : sized           ? str(stored) + " bytes of data"
                                 : std::string("its data")) +
              " at byte " + str(offset) + ", past the file's end (" + str(at.file_bytes) +
              " bytes)");
    }
  }
  if (!parts.has_layout) {
    parts.has_layout = true;
    parts.layout_name = m.what();
    parts.layout_class = static_cast<unsigned>(layout_class);
    parts.stored_bytes = stored;
    parts.allocated = allocated && sized;
    parts.chunk_dims = chunk_dims;
    parts.chunk_element = element;
  }
}

// A filter pipeline message: HDF5 1.10.8 takes a filter's name to its NUL wherever that is.
void check_filter_pipeline(Fields& m) {
  const std::uint64_t version = m.take(1);
  if (version < 1 || version > 2) unknown_version(m.what(), version, "1 and 2");
  const std::uint64_t filters = m.take(1);
  if (filters > kMaxFilters) {
    damaged(m.what() + " lists " + str(filters) + " filters (at most " + str(kMaxFilters) + ")");
  }
  if (version == 1) m.skip(6);
  for (std::uint64_t i = 0; i < filters; ++i) {
    const std::uint64_t id = m.take(2);
    const std::uint64_t name_bytes = version == 1 || id >= 256 ? m.take(2) : 0;
    m.skip(2);  // flags
    const std::uint64_t values = m.take(2);
    if (version == 1 && name_bytes % 8 != 0) {
      damaged(m.what() + " gives filter " + str(i) + " a name of " + str(name_bytes) +
              " bytes, not a multiple of 8");
    }
    if (name_bytes > 0) {
      const std::size_t name = m.name_length("a filter's name");
      if (name >= name_bytes) {
        damaged(m.what() + " gives filter " + str(i) + " a name not NUL-terminated within its " +
                str(name_bytes) + " bytes");
      }
      m.skip(name_bytes);
    }
    m.skip(checked_mul(values, 4, m.what() + "'s filter values"));
    if (version == 1 && values % 2 == 1) m.skip(4);
  }
}

}  // namespace

void check_dataset_message(unsigned type, unsigned flags, const unsigned char* data,
                           std::size_t size, const std::string& name, FileBytes& file,
                           DatasetParts& parts) {
  const Hdf5Addressing& at = file.addressing();
  Fields m(data, size, name);
  switch (type) {
    case kDataspaceMessage: {
      refuse_shared(flags, name);
      std::uint64_t rank = 0;
      const std::uint64_t values = parse_dataspace(m, at, &rank);
      if (!parts.has_space) {
        parts.has_space = true;
        parts.rank = rank;
        parts.values = values;
      }
      break;
    }
    case kDatatypeMessage: {
      refuse_shared(flags, name);
      const std::uint64_t bytes = parse_datatype(m, at, 0);
      if (!parts.has_type) {
        parts.has_type = true;
        parts.value_bytes = bytes;
      }
      break;
    }
    case kOldFillValueMessage:
    case kFillValueMessage:
      refuse_shared(flags, name);
      check_fill_value(m, type, parts);
      break;
    case kLayoutMessage:
      check_layout(m, file, parts);
      break;
    case kFilterPipelineMessage:
      refuse_shared(flags, name);
      check_filter_pipeline(m);
      break;
    case kExternalFilesMessage:
      unsupported("keeps its data in external files (" + name +
                  "), outside this one, which gladius does not read");
    default:
      break;
  }
}

void check_dataset_parts(const DatasetParts& p) {
  const bool typed = p.has_space && p.has_type;
  const std::uint64_t data_bytes =
      typed ? checked_mul(p.values, p.value_bytes, "its data") : std::uint64_t{0};
  if (p.has_type && p.has_fill && p.fill_bytes != 0 && p.fill_bytes != p.value_bytes) {
    damaged(p.fill_name + " holds a " + str(p.fill_bytes) + "-byte fill value for values of " +
            str(p.value_bytes) + " bytes");
  }
  if (!p.has_layout) return;
  if (p.layout_class == 0 && typed && p.stored_bytes != data_bytes) {
    damaged(p.layout_name + " holds " + str(p.stored_bytes) + " bytes of compact data; its " +
            str(p.values) + " values of " + str(p.value_bytes) + " bytes take " + str(data_bytes));
  }
  if (p.layout_class == 1 && typed && p.allocated && p.stored_bytes < data_bytes) {
    damaged(p.layout_name + " stores " + str(p.stored_bytes) + " bytes of contiguous data; its " +
            str(p.values) + " values of " + str(p.value_bytes) + " bytes take " + str(data_bytes));
  }
  if (p.layout_class == 2) {
    if (p.has_space && p.chunk_dims - 1 != p.rank) {
      damaged(p.layout_name + " gives chunks " + str(p.chunk_dims - 1) +
              " dimensions; the dataspace has " + str(p.rank));
    }
    if (p.has_type && p.chunk_element != 0 && p.chunk_element != p.value_bytes) {
      damaged(p.layout_name + " gives chunks " + str(p.chunk_element) + "-byte elements; the " +
              "datatype's are " + str(p.value_bytes) + " bytes");
    }
  }
}

}  // namespace gladius::data_detail
