// libFuzzer target: arbitrary bytes as a TOML file, read both as a training config
// (load_config_toml) and as a sweep grid (load_sweep_grid). An exception is a refusal, as
// intended; a crash, a sanitizer report or a stack overflow (deep nesting) is a bug.
#include <cstddef>
#include <cstdint>
#include <exception>

#include "fuzz/fuzz_input_file.hpp"
#include "gladius/off_gladius_config.hpp"
#include "host/core/sweep_grid.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = gladius::fuzz::write_input("config.toml", data, size);
  try {
    (void)gladius::load_config_toml(file);
  } catch (const std::exception&) {
    // refused with a message: the outcome wanted for a bad file
  }
  try {
    (void)gladius::load_sweep_grid(file);
  } catch (const std::exception&) {
  }
  return 0;
}
