// One attribute message, as an object header or a dense store's heap holds it, checked within
// its bytes before HDF5 decodes it looking an attribute up.
#pragma once

#include <cstddef>
#include <string>

#include "host/data/hdf5_object_header_check.hpp"

namespace gladius::data_detail {

// One attribute message (as in an object header or a dense store's heap object): its name,
// datatype and dataspace must fit the sizes it states, and those and its values must fit
// within the message.
void check_attribute_message(const unsigned char* data, std::size_t size, const Hdf5Addressing& at,
                             const std::string& what);

}  // namespace gladius::data_detail
