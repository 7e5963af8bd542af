// libFuzzer target: load_checkpoint on arbitrary bytes. The input's last 8 bytes are replaced
// by the FNV-1a checksum of the rest before loading, so that mutations reach the header and
// section parsing instead of stopping at the checksum (whose check is one comparison). An
// exception is a refusal, as intended; a crash, a sanitizer report or a giant allocation is a
// bug.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <exception>
#include <vector>

#include "fuzz/fuzz_input_file.hpp"
#include "gladius/checkpoint.hpp"
#include "host/core/binary_file_format.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::uint8_t> bytes(data, data + size);
  if (bytes.size() >= sizeof(std::uint64_t)) {
    const std::size_t body = bytes.size() - sizeof(std::uint64_t);
    const std::uint64_t sum = gladius::fnv1a64(reinterpret_cast<const char*>(bytes.data()), body);
    std::memcpy(bytes.data() + body, &sum, sizeof(sum));
  }
  const auto file = gladius::fuzz::write_input("checkpoint.gckpt", bytes.data(), bytes.size());
  try {
    (void)gladius::load_checkpoint(file);
  } catch (const std::exception&) {
    // refused with a message: the outcome wanted for a bad file
  }
  return 0;
}
