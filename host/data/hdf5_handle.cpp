#include "host/data/hdf5_handle.hpp"

#include <cstdint>
#include <string>

namespace gladius::data_detail {

std::string hdf5_type_name(hid_t type) {
  const std::size_t bytes = H5Tget_size(type);
  switch (H5Tget_class(type)) {
    case H5T_INTEGER: {
      const bool is_signed = H5Tget_sign(type) == H5T_SGN_2;
      return std::string(is_signed ? "int" : "uint") + std::to_string(8 * bytes);
    }
    case H5T_FLOAT:
      return "float" + std::to_string(8 * bytes);
    case H5T_ENUM:
      return is_h5py_bool(type) ? "bool" : "enum";
    case H5T_STRING:
      return "string";
    case H5T_COMPOUND:
      return "compound";
    case H5T_ARRAY:
      return "array";
    case H5T_VLEN:
      return "vlen";
    case H5T_OPAQUE:
      return "opaque";
    case H5T_REFERENCE:
      return "reference";
    case H5T_BITFIELD:
      return "bitfield";
    default:
      return "unknown type";
  }
}

bool is_h5py_bool(hid_t type) {
  if (H5Tget_class(type) != H5T_ENUM || H5Tget_size(type) != 1 || H5Tget_nmembers(type) != 2) {
    return false;
  }
  for (unsigned i = 0; i < 2; ++i) {
    char* name = H5Tget_member_name(type, i);
    if (name == nullptr) return false;
    const std::string member(name);
    H5free_memory(name);
    std::int8_t value = -1;
    if (H5Tget_member_value(type, i, &value) < 0) return false;
    if (!((member == "FALSE" && value == 0) || (member == "TRUE" && value == 1))) return false;
  }
  return true;
}

Hid make_h5py_bool_type() {
  Hid type(H5Tenum_create(H5T_NATIVE_INT8));
  const std::int8_t false_value = 0;
  const std::int8_t true_value = 1;
  if (!type || H5Tenum_insert(type.get(), "FALSE", &false_value) < 0 ||
      H5Tenum_insert(type.get(), "TRUE", &true_value) < 0) {
    return Hid();
  }
  return type;
}

}  // namespace gladius::data_detail
