// safetensors, as the format's specification defines it: u64 header size N, N bytes of a JSON
// object { name: {dtype, shape, data_offsets: [begin, end)} ..., "__metadata__": {str: str} },
// then the byte buffer the offsets index. The offsets run back to back from 0 to the buffer's
// end with no gap, which readers check.
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gladius/network_export.hpp"
#include "host/export/little_endian.hpp"

namespace gladius {

std::string safetensors_bytes(const std::vector<ExportedTensor>& tensors,
                              const ExportMetadata& metadata) {
  // ordered_json keeps the tensors in layer order, so the file reads in the order it is laid out.
  nlohmann::ordered_json header = nlohmann::ordered_json::object();
  if (!metadata.empty()) {
    nlohmann::ordered_json strings = nlohmann::ordered_json::object();
    for (const auto& [key, value] : metadata) strings[key] = value;
    header["__metadata__"] = strings;
  }
  std::uint64_t offset = 0;
  for (const ExportedTensor& t : tensors) {
    if (t.name.empty() || t.name == "__metadata__" || header.contains(t.name)) {
      throw std::invalid_argument("safetensors: tensor name '" + t.name +
                                  "' is empty, reserved or repeated");
    }
    std::uint64_t elements = 1;
    for (std::int64_t d : t.shape) elements *= static_cast<std::uint64_t>(d);
    if (elements != t.values.size()) {
      throw std::invalid_argument("safetensors: tensor " + t.name + " has " +
                                  std::to_string(t.values.size()) +
                                  " values, not the product of its shape");
    }
    const std::uint64_t end = offset + 4 * static_cast<std::uint64_t>(t.values.size());
    header[t.name] = {{"dtype", "F32"}, {"shape", t.shape}, {"data_offsets", {offset, end}}};
    offset = end;
  }
  std::string text = header.dump();
  // Padded with spaces to a multiple of 8, as the reference writer does, so every tensor
  // starts 8-byte aligned.
  text.append((8 - text.size() % 8) % 8, ' ');
  std::string out;
  out.reserve(8 + text.size() + offset);
  export_detail::append_u64(out, text.size());
  out += text;
  for (const ExportedTensor& t : tensors) export_detail::append_floats(out, t.values);
  return out;
}

}  // namespace gladius
