// The datatype and dataspace descriptions (hdf5_datatype_dataspace.hpp), parsed.
#include "host/data/hdf5_datatype_dataspace.hpp"

#include "host/data/hdf5_format.hpp"

namespace gladius::data_detail {

std::uint64_t parse_datatype(Fields& f, const Hdf5Addressing& at, int depth,
                             unsigned* type_class_out) {
  if (depth > kMaxTypeNesting) {
    damaged(f.what() + " nests datatypes more than " + str(kMaxTypeNesting) + " deep");
  }
  const std::uint64_t word = f.take(4);
  const auto type_class = static_cast<unsigned>(word & 0x0f);
  const auto version = static_cast<unsigned>((word >> 4) & 0x0f);
  const std::uint64_t bits = word >> 8;
  if (version < 1 || version > 3) {
    unknown_version(f.what(), version, "1 to 3");
  }
  const std::uint64_t size = f.take(4);
  if (size == 0) damaged(f.what() + " is a type of 0 bytes");
  if (type_class_out != nullptr) *type_class_out = type_class;
  switch (type_class) {
    case 0:  // fixed-point: bit offset, precision
    case 4:  // bitfield: the same
      f.skip(4);
      break;
    case 1:  // floating point: bit offset, precision, exponent and mantissa fields, bias
      f.skip(12);
      break;
    case 2:  // time: precision
      f.skip(2);
      break;
    case 3:  // string
    case 7:  // reference
      break;
    case 5:  // opaque: a tag whose padded length the class bits give
      f.skip(bits & 0xff);
      break;
    case 6: {  // compound
      const std::uint64_t members = bits & 0xffff;
      if (members == 0) damaged(f.what() + " holds a compound without members");
      for (std::uint64_t m = 0; m < members; ++m) {
        const std::size_t name = f.name_length("a compound member's name");
        f.skip(version >= 3 ? name + 1 : (name + 8) / 8 * 8);
        const std::uint64_t offset = f.take(version >= 3 ? bytes_to_encode(size) : 4);
        std::uint64_t elements = 1;
        if (version == 1) {  // the member's own array dimensions, before array types existed
          const std::uint64_t rank = f.take(1);
          if (rank > 4) {
            damaged(f.what() + " holds a compound member of " + str(rank) +
                    " dimensions (at most 4)");
          }
          f.skip(3 + 4 + 4);
          for (int d = 0; d < 4; ++d) {
            const std::uint64_t dim = f.take(4);
            if (static_cast<std::uint64_t>(d) < rank) {
              elements = checked_mul(elements, dim, f.what() + "'s compound member");
            }
          }
        }
        const std::uint64_t member_bytes =
            checked_mul(parse_datatype(f, at, depth + 1), elements, f.what() + "'s member");
        if (offset > size || member_bytes > size - offset) {
          damaged(f.what() + " holds a compound member at offset " + str(offset) + " of " +
                  str(member_bytes) + " bytes, past the compound's " + str(size));
        }
      }
      break;
    }
    case 8: {  // enumeration: a base type, then the names, then the values
      const std::uint64_t members = bits & 0xffff;
      unsigned base_class = 0;
      const std::uint64_t base = parse_datatype(f, at, depth + 1, &base_class);
      if (base_class != kFixedPointClass) {
        damaged(f.what() + " holds an enum over a type of class " + str(base_class) +
                " (an enum's base is an integer)");
      }
      if (base != size) {
        damaged(f.what() + " holds a " + str(size) + "-byte enum over a " + str(base) +
                "-byte base (the sizes must agree)");
      }
      for (std::uint64_t m = 0; m < members; ++m) {
        const std::size_t name = f.name_length("an enum member's name");
        f.skip(version >= 3 ? name + 1 : (name + 8) / 8 * 8);
      }
      f.skip(checked_mul(members, base, f.what() + "'s enum values"));
      break;
    }
    case 9: {  // variable length: a base type; each value is stored as a global heap reference
      parse_datatype(f, at, depth + 1);
      const std::uint64_t stored = 4 + at.address_bytes + 4;
      if (size != stored) {
        damaged(f.what() + " holds a variable-length type of " + str(size) +
                " bytes; its stored form takes " + str(stored));
      }
      break;
    }
    case 10: {  // array
      if (version < 2) damaged(f.what() + " holds an array type of version 1");
      const std::uint64_t rank = f.take(1);
      if (rank > kMaxRank) {
        damaged(f.what() + " holds an array of " + str(rank) + " dimensions (at most 32)");
      }
      if (version < 3) f.skip(3);
      std::uint64_t elements = 1;
      for (std::uint64_t d = 0; d < rank; ++d) {
        elements = checked_mul(elements, f.take(4), f.what() + "'s array");
      }
      if (version < 3) f.skip(4 * rank);  // dimension permutation
      const std::uint64_t base = parse_datatype(f, at, depth + 1);
      if (checked_mul(elements, base, f.what() + "'s array") != size) {
        damaged(f.what() + " holds a " + str(size) + "-byte array of " + str(elements) +
                " elements of " + str(base) + " bytes");
      }
      break;
    }
    default:
      damaged(f.what() + " holds a type of unknown class " + str(type_class));
  }
  return size;
}

std::uint64_t parse_dataspace(Fields& f, const Hdf5Addressing& at, std::uint64_t* rank_out) {
  const std::uint64_t version = f.take(1);
  if (version < 1 || version > 2) {
    unknown_version(f.what(), version, "1 and 2");
  }
  const std::uint64_t rank = f.take(1);
  if (rank > kMaxRank) {
    damaged(f.what() + " is of " + str(rank) + " dimensions (at most 32)");
  }
  if (rank_out != nullptr) *rank_out = rank;
  const std::uint64_t flags = f.take(1);
  bool null = false;
  if (version == 2) {
    const std::uint64_t kind = f.take(1);  // scalar, simple or null
    if (kind > 2) damaged(f.what() + " is of unknown kind " + str(kind));
    null = kind == 2;
  } else {
    f.skip(5);
  }
  std::uint64_t elements = 1;
  for (std::uint64_t d = 0; d < rank; ++d) {
    elements = checked_mul(elements, f.take(at.length_bytes), f.what() + "'s dataspace");
  }
  if (flags & 1) f.skip(rank * at.length_bytes);      // maximum dimensions
  if (version == 1 && (flags & 2)) f.skip(rank * 4);  // permutation indices
  return null ? 0 : elements;
}

}  // namespace gladius::data_detail
