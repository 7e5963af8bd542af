#include "host/data/hdf5_types.hpp"

#include <array>
#include <cstdint>
#include <cstring>
#include <string>

namespace gladius::data_detail {
namespace {

// H5Tequal compares class, size, byte order, precision, offset, padding and (for floats) the
// sign, exponent and mantissa fields: a type equal to one of these is exactly what it says.
bool equals_any(hid_t type, std::initializer_list<hid_t> accepted) {
  for (hid_t known : accepted) {
    if (H5Tequal(type, known) > 0) return true;
  }
  return false;
}

}  // namespace

bool is_standard_integer(hid_t type) {
  return H5Tget_class(type) == H5T_INTEGER &&
         equals_any(type, {H5T_STD_I8LE, H5T_STD_I8BE, H5T_STD_I16LE, H5T_STD_I16BE, H5T_STD_I32LE,
                           H5T_STD_I32BE, H5T_STD_I64LE, H5T_STD_I64BE, H5T_STD_U8LE, H5T_STD_U8BE,
                           H5T_STD_U16LE, H5T_STD_U16BE, H5T_STD_U32LE, H5T_STD_U32BE,
                           H5T_STD_U64LE, H5T_STD_U64BE});
}

bool is_standard_float(hid_t type) {
  return H5Tget_class(type) == H5T_FLOAT &&
         equals_any(type, {H5T_IEEE_F32LE, H5T_IEEE_F32BE, H5T_IEEE_F64LE, H5T_IEEE_F64BE});
}

std::string hdf5_type_name(hid_t type) {
  const std::size_t bytes = H5Tget_size(type);
  switch (H5Tget_class(type)) {
    case H5T_INTEGER: {
      if (!is_standard_integer(type))
        return "a non-standard " + std::to_string(bytes) + "-byte integer";
      const bool is_signed = H5Tget_sign(type) == H5T_SGN_2;
      return std::string(is_signed ? "int" : "uint") + std::to_string(8 * bytes);
    }
    case H5T_FLOAT:
      if (!is_standard_float(type)) return "a non-IEEE " + std::to_string(bytes) + "-byte float";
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
  const Hid base(H5Tget_super(type));
  if (!base || H5Tget_size(base.get()) != 1 ||
      !equals_any(base.get(), {H5T_STD_I8LE, H5T_STD_I8BE, H5T_STD_U8LE, H5T_STD_U8BE})) {
    return false;
  }
  bool has_false = false, has_true = false;
  for (unsigned i = 0; i < 2; ++i) {
    char* name = H5Tget_member_name(type, i);
    if (name == nullptr) return false;
    const std::string member(name);
    H5free_memory(name);
    // One byte is what the base type checked above makes HDF5 write; the rest is slack.
    std::array<unsigned char, 16> value{};
    if (H5Tget_member_value(type, i, value.data()) < 0) return false;
    if (member == "FALSE" && value[0] == 0 && !has_false) {
      has_false = true;
    } else if (member == "TRUE" && value[0] == 1 && !has_true) {
      has_true = true;
    } else {
      return false;
    }
  }
  return has_false && has_true;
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
