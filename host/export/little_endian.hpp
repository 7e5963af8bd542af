// Little-endian bytes appended to a string, whatever the host's byte order: every exported
// format (docs/DESIGN.md section 7) stores its integers and floats so.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace gladius::export_detail {

void append_u16(std::string& out, std::uint16_t value);
void append_u32(std::string& out, std::uint32_t value);
void append_u64(std::string& out, std::uint64_t value);
// IEEE-754 binary32 values, 4 bytes each.
void append_floats(std::string& out, const std::vector<float>& values);

}  // namespace gladius::export_detail
