// TOML files named by the user (training configs, sweep grids), read into cpptoml's tree with
// everything that would hang, exhaust or crash the parser refused first, by name: a file that
// is not regular (a FIFO blocks the reader), one larger than kMaxTomlBytes, and nesting deeper
// than kMaxTomlDepth (cpptoml recurses once per nested array or inline table, and its tables,
// dotted keys' included, free themselves recursively: 50 000 levels overflow the stack).
#pragma once

#include <cpptoml.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

namespace gladius {

inline constexpr std::uintmax_t kMaxTomlBytes = std::uintmax_t{1} << 20;
inline constexpr int kMaxTomlDepth = 32;

// Throws std::invalid_argument "<file>: ..." for a file that cannot be read as above, and for
// text cpptoml rejects ("not valid TOML: ..."). A UTF-8 byte-order mark is skipped.
std::shared_ptr<cpptoml::table> read_toml_file(const std::filesystem::path& file,
                                               const std::string& role);

// How deeply the text nests tables and arrays: the deepest point of [table.headers] plus
// dotted.keys plus open [arrays and {inline tables}, outside strings and comments. Malformed
// text is measured as far as it goes (the parser reports what is wrong with it).
int toml_nesting_depth(std::string_view text);

}  // namespace gladius
