// One attribute message (hdf5_attribute_message.hpp), checked.
#include "host/data/hdf5_attribute_message.hpp"

#include <cstdint>
#include <cstring>

#include "host/data/hdf5_bytes.hpp"
#include "host/data/hdf5_datatype_dataspace.hpp"

namespace gladius::data_detail {
namespace {

std::size_t pad8(std::size_t v) {
  return (v + 7) & ~std::size_t{7};
}

}  // namespace

void check_attribute_message(const unsigned char* data, std::size_t size, const Hdf5Addressing& at,
                             const std::string& what) {
  Fields f(data, size, what);
  const std::uint64_t version = f.take(1);
  if (version < 1 || version > 3) {
    unknown_version(what, version, "1 to 3");
  }
  const std::uint64_t flags = f.take(1);  // reserved in version 1
  if (version >= 2 && flags > 3) damaged(what + " has unknown flags " + str(flags));
  if (version >= 2 && flags != 0) {
    unsupported(std::string("keeps the ") + (flags & 1 ? "datatype" : "dataspace") + " of " + what +
                " in another object (shared), which gladius does not read");
  }
  const std::size_t name_bytes = static_cast<std::size_t>(f.take(2));
  const std::size_t type_bytes = static_cast<std::size_t>(f.take(2));
  const std::size_t space_bytes = static_cast<std::size_t>(f.take(2));
  if (version == 3) f.skip(1);  // the name's character set
  // Version 1 pads each part to 8 bytes.
  auto span = [&](std::size_t v) { return version == 1 ? pad8(v) : v; };
  const std::size_t name_at = f.used();
  const std::size_t type_at = name_at + span(name_bytes);
  const std::size_t space_at = type_at + span(type_bytes);
  const std::size_t values_at = space_at + span(space_bytes);
  if (values_at > size) {
    damaged(what + " claims a " + str(name_bytes) + "-byte name, a " + str(type_bytes) +
            "-byte datatype and a " + str(space_bytes) + "-byte dataspace (" + str(values_at) +
            " bytes with its header" + (version == 1 ? " and padding" : "") + ") but holds " +
            str(size));
  }
  if (name_bytes == 0 || data[name_at + name_bytes - 1] != 0 ||
      std::memchr(data + name_at, 0, name_bytes - 1) != nullptr) {
    damaged(what + "'s name is not NUL-terminated at the end of its declared " + str(name_bytes) +
            " bytes");
  }
  const std::string named = what + " (\"" +
                            std::string(reinterpret_cast<const char*>(data + name_at),
                                        name_bytes == 0 ? 0 : name_bytes - 1) +
                            "\")";
  Fields type(data + type_at, type_bytes, named + "'s datatype");
  const std::uint64_t value_bytes = parse_datatype(type, at, 0);
  Fields space(data + space_at, space_bytes, named + "'s dataspace");
  const std::uint64_t values = parse_dataspace(space, at);
  const std::uint64_t all = checked_mul(values, value_bytes, named + "'s value");
  if (all > size - values_at) {
    damaged(named + " holds " + str(values) + " value(s) of " + str(value_bytes) + " bytes (" +
            str(all) + ") but has only " + str(size - values_at) +
            " bytes left after its name, datatype and dataspace");
  }
}

}  // namespace gladius::data_detail
