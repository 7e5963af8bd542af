// libFuzzer target: read_csv_matrix (the observations of `gladius q`) on arbitrary bytes, with
// any column count and with the 4 columns a CartPole network expects. An exception is a
// refusal, as intended; a crash or a sanitizer report is a bug.
#include <cstddef>
#include <cstdint>
#include <exception>

#include "fuzz/fuzz_input_file.hpp"
#include "host/cli/csv_matrix.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = gladius::fuzz::write_input("matrix.csv", data, size);
  for (int columns : {0, 4}) {
    try {
      (void)gladius::cli::read_csv_matrix(file, columns);
    } catch (const std::exception&) {
      // refused with a message: the outcome wanted for a bad file
    }
  }
  return 0;
}
