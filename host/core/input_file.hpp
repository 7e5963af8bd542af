// Files named by the user, checked before anything reads them: a FIFO would block the reader
// forever, a device never ends, a directory or an unreadable file would surface later as a
// misleading parse error. Every refusal names the file and says what it is instead.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace gladius {

// Throws std::runtime_error "<file>: ..." when `file` does not exist, is not a regular file
// (a directory, FIFO, socket or device) or cannot be opened for reading (permission denied).
// `role` says what the file was given as ("config file", "checkpoint"). Returns its size in
// bytes. Never blocks: a FIFO is opened non-blocking and refused.
std::uintmax_t check_input_file(const std::filesystem::path& file, const std::string& role);

// check_input_file, then the whole content; refuses a file larger than `max_bytes` (naming the
// limit) before reading it.
std::string read_input_file(const std::filesystem::path& file, const std::string& role,
                            std::uintmax_t max_bytes);

}  // namespace gladius
