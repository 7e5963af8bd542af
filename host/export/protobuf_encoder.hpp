// The few pieces of the protocol-buffers wire format an ONNX model needs (the encoding guide of
// protobuf: a field is a varint key (number << 3 | wire type) and its value; integers are varints
// (wire type 0), strings, bytes and nested messages length-prefixed (wire type 2)). ONNX's
// schema is proto2, so repeated integers are written one key per value, unpacked.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace gladius::export_detail {

class ProtobufMessage {
 public:
  // int32, int64 and enum fields: negative values as their 64-bit two's complement, as protobuf
  // encodes them.
  ProtobufMessage& integer(int field, std::int64_t value) {
    key(field, 0);
    varint(static_cast<std::uint64_t>(value));
    return *this;
  }
  // string and bytes fields.
  ProtobufMessage& bytes(int field, std::string_view value) {
    key(field, 2);
    varint(value.size());
    bytes_.append(value);
    return *this;
  }
  ProtobufMessage& message(int field, const ProtobufMessage& value) {
    return bytes(field, value.bytes_);
  }
  const std::string& encoded() const { return bytes_; }

 private:
  void key(int field, int wire_type) {
    varint((static_cast<std::uint64_t>(field) << 3) | static_cast<std::uint64_t>(wire_type));
  }
  void varint(std::uint64_t value) {
    while (value >= 0x80) {
      bytes_.push_back(static_cast<char>((value & 0x7f) | 0x80));
      value >>= 7;
    }
    bytes_.push_back(static_cast<char>(value));
  }

  std::string bytes_;
};

}  // namespace gladius::export_detail
