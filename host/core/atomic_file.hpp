// Writing a file so that readers see either the old content or the whole new content.
#pragma once

#include <filesystem>
#include <string_view>

namespace gladius {

// Writes `content` to "<file>.tmp.<pid>" in the same folder (created when missing), flushes it,
// then renames it over `file`. Throws std::runtime_error naming the file on any failure (and
// removes the temporary).
void write_file_atomically(const std::filesystem::path& file, std::string_view content);

}  // namespace gladius
