#include "host/data/hdf5_vlen_reference.hpp"

#include <vector>

#include "host/data/hdf5_handle.hpp"
#include "host/data/little_endian.hpp"

namespace gladius::data_detail {
namespace {

constexpr const char* kConversionName = "gladius: stored variable-length reference";

// A soft conversion from a variable-length string to an opaque type of the stored size: the
// attribute's bytes arrive in the buffer in their stored form, and are left as they are.
herr_t keep_stored_bytes(hid_t source, hid_t destination, H5T_cdata_t* data, size_t, size_t, size_t,
                         void*, void*, hid_t) {
  if (data->command == H5T_CONV_INIT) {
    if (H5Tis_variable_str(source) <= 0 || H5Tget_class(destination) != H5T_OPAQUE ||
        H5Tget_size(destination) != H5Tget_size(source)) {
      return -1;  // not the one pair this conversion is for
    }
    data->need_bkg = H5T_BKG_NO;
  }
  return 0;
}

}  // namespace

std::optional<VlenReference> read_vlen_reference(hid_t attribute, std::size_t address_bytes) {
  const std::size_t stored = 4 + address_bytes + 4;  // length, collection address, index
  const Hid file_type(H5Aget_type(attribute));
  const Hid opaque(H5Tcreate(H5T_OPAQUE, stored));
  if (!file_type || !opaque) return std::nullopt;
  if (H5Tregister(H5T_PERS_SOFT, kConversionName, file_type.get(), opaque.get(),
                  keep_stored_bytes) < 0) {
    return std::nullopt;
  }
  std::vector<unsigned char> bytes(stored);
  const herr_t read = H5Aread(attribute, opaque.get(), bytes.data());
  H5Tunregister(H5T_PERS_SOFT, kConversionName, file_type.get(), opaque.get(), keep_stored_bytes);
  if (read < 0) return std::nullopt;
  VlenReference r;
  r.length = little_endian(bytes.data(), 4);
  r.collection = little_endian(bytes.data() + 4, address_bytes);
  r.index = little_endian(bytes.data() + 4 + address_bytes, 4);
  return r;
}

}  // namespace gladius::data_detail
