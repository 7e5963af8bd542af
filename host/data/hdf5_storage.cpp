#include "host/data/hdf5_storage.hpp"

#include <array>
#include <string>
#include <vector>

#include "host/data/hdf5_handle.hpp"

namespace gladius::data_detail {
namespace {

std::string filter_name(H5Z_filter_t id) {
  switch (id) {
    case H5Z_FILTER_DEFLATE:
      return "gzip";
    case H5Z_FILTER_SHUFFLE:
      return "shuffle";
    case H5Z_FILTER_FLETCHER32:
      return "fletcher32";
    case H5Z_FILTER_SZIP:
      return "szip";
    case H5Z_FILTER_NBIT:
      return "nbit";
    case H5Z_FILTER_SCALEOFFSET:
      return "scaleoffset";
    case 32000:
      return "lzf";  // h5py's own filter, registered under this id
    default:
      return "filter " + std::to_string(id);
  }
}

}  // namespace

std::string StorageBudget::admit(hid_t dataset, std::uintmax_t logical_bytes) {
  const Hid plist(H5Dget_create_plist(dataset));
  if (!plist) return "has no readable creation properties (is the file corrupt?)";
  const H5D_layout_t layout = H5Pget_layout(plist.get());
  if (layout != H5D_CONTIGUOUS && layout != H5D_CHUNKED && layout != H5D_COMPACT) {
    return "is a virtual dataset (its data lives in other files); gladius reads only data "
           "stored in the file itself";
  }
  if (H5Pget_external_count(plist.get()) != 0) {
    return "keeps its data in external files; gladius reads only data stored in the file itself";
  }

  std::uintmax_t expansion = 1;
  const int filters = H5Pget_nfilters(plist.get());
  if (filters < 0) return "has an unreadable filter pipeline (is the file corrupt?)";
  for (int i = 0; i < filters; ++i) {
    unsigned flags = 0;
    std::size_t values = 0;  // the filter's parameters are not needed
    std::array<char, 64> name{};
    unsigned config = 0;
    const H5Z_filter_t id = H5Pget_filter2(plist.get(), static_cast<unsigned>(i), &flags, &values,
                                           nullptr, name.size(), name.data(), &config);
    if (id == H5Z_FILTER_DEFLATE) {
      expansion = kDeflateExpansion;
    } else if (id != H5Z_FILTER_SHUFFLE && id != H5Z_FILTER_FLETCHER32) {
      return "is compressed with " + filter_name(id) +
             "; gladius reads datasets stored plain or with gzip (h5py's compression=\"gzip\")";
    }
    if (H5Zfilter_avail(id) <= 0) {
      return "needs the HDF5 filter " + filter_name(id) + ", which this HDF5 library lacks";
    }
  }
  if (layout == H5D_CHUNKED && filters > 0) {
    const Hid type(H5Dget_type(dataset));
    const std::size_t element = H5Tget_size(type.get());
    std::array<hsize_t, H5S_MAX_RANK> chunk{};
    const int rank = H5Pget_chunk(plist.get(), static_cast<int>(chunk.size()), chunk.data());
    if (rank <= 0 || element == 0) return "has an unreadable chunk shape (is the file corrupt?)";
    std::uintmax_t chunk_bytes = element;
    for (int d = 0; d < rank; ++d) {
      if (chunk[static_cast<std::size_t>(d)] == 0 ||
          __builtin_mul_overflow(chunk_bytes, chunk[static_cast<std::size_t>(d)], &chunk_bytes) ||
          chunk_bytes > kMaxFilteredChunkBytes) {
        return "has compressed chunks larger than " + std::to_string(kMaxFilteredChunkBytes >> 20) +
               " MiB each; rewrite it with smaller chunks (h5py's default chunks are at most 1 "
               "MiB)";
      }
    }
  }

  const hsize_t stored = H5Dget_storage_size(dataset);
  if (stored > file_bytes_ - used_bytes_) {
    return "claims " + std::to_string(stored) + " bytes of storage but only " +
           std::to_string(file_bytes_ - used_bytes_) + " of the file's " +
           std::to_string(file_bytes_) +
           " bytes are not taken by the datasets before it (is the file truncated or corrupt?)";
  }
  std::uintmax_t capacity = 0;
  if (__builtin_mul_overflow(static_cast<std::uintmax_t>(stored), expansion, &capacity)) {
    capacity = UINTMAX_MAX;
  }
  if (logical_bytes > capacity) {
    return "declares " + std::to_string(logical_bytes) + " bytes of data but the file stores " +
           std::to_string(stored) + " bytes for it" +
           (expansion > 1 ? " (gzip expands at most " + std::to_string(expansion) + "-fold)" : "") +
           "; its shape is larger than its data (is the file truncated or corrupt?)";
  }
  used_bytes_ += stored;
  return "";
}

}  // namespace gladius::data_detail
