// numpy's .npy (format version 1.0) and .npz files, as numpy.lib.format writes them: the magic
// "\x93NUMPY", the version, a u16 header length and a Python dict literal padded with spaces and
// a newline so the data starts on a multiple of 64 bytes.
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/network_export.hpp"
#include "host/export/little_endian.hpp"
#include "host/export/zip_archive.hpp"

namespace gladius {

std::string npy_bytes(const ExportedTensor& tensor) {
  std::uint64_t elements = 1;
  std::string shape = "(";
  for (std::size_t i = 0; i < tensor.shape.size(); ++i) {
    if (i > 0) shape += ", ";
    shape += std::to_string(tensor.shape[i]);
    elements *= static_cast<std::uint64_t>(tensor.shape[i]);
  }
  shape += tensor.shape.size() == 1 ? ",)" : ")";
  if (elements != tensor.values.size()) {
    throw std::invalid_argument("npy: tensor " + tensor.name + " has " +
                                std::to_string(tensor.values.size()) +
                                " values, not the product of its shape " + shape);
  }
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': " + shape + ", }";
  constexpr std::size_t kPrefix = 10;  // magic (6), version (2), header length (2)
  constexpr std::size_t kAlign = 64;
  header.append((kAlign - (kPrefix + header.size() + 1) % kAlign) % kAlign, ' ');
  header += '\n';
  std::string out = "\x93NUMPY";
  out += '\x01';
  out += '\x00';
  export_detail::append_u16(out, static_cast<std::uint16_t>(header.size()));
  out += header;
  export_detail::append_floats(out, tensor.values);
  return out;
}

std::string npz_bytes(const std::vector<ExportedTensor>& tensors) {
  export_detail::ZipArchive zip;
  for (const ExportedTensor& t : tensors) zip.add(t.name + ".npy", npy_bytes(t));
  return zip.finish();
}

}  // namespace gladius
