#include "host/core/toml_file.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "host/core/input_file.hpp"

namespace gladius {
namespace {

// Where `text` continues after a string that opens at `i` (at its quote); the end when the
// string is never closed.
std::size_t skip_string(std::string_view text, std::size_t i) {
  const char quote = text[i];
  const bool multiline = text.substr(i, 3) == std::string(3, quote);
  const bool escapes = quote == '"';  // literal strings ('...') have no escapes
  std::size_t j = i + (multiline ? 3 : 1);
  while (j < text.size()) {
    if (escapes && text[j] == '\\') {
      j += 2;
      continue;
    }
    if (multiline ? text.substr(j, 3) == std::string(3, quote) : text[j] == quote) {
      return j + (multiline ? 3 : 1);
    }
    if (!multiline && text[j] == '\n') return j;  // unterminated: the parser says so
    ++j;
  }
  return text.size();
}

}  // namespace

int toml_nesting_depth(std::string_view text) {
  std::vector<char> open;  // '[' and '{' of values not yet closed
  int header = 0;          // tables the last [header] or [[header]] descends into
  int key_dots = 0;        // dots of the key being read
  bool in_key = true;      // reading a key (up to '=') rather than a value
  bool line_start = true;  // nothing but blanks since the line began, outside any value
  int deepest = 0;
  auto note = [&](int depth) { deepest = std::max(deepest, depth); };
  for (std::size_t i = 0; i < text.size();) {
    const char c = text[i];
    if (c == '"' || c == '\'') {
      i = skip_string(text, i);
      line_start = false;
      continue;
    }
    if (c == '#') {
      while (i < text.size() && text[i] != '\n') ++i;
      continue;
    }
    if (c == '\n') {
      if (open.empty()) {
        in_key = true;
        key_dots = 0;
        line_start = true;
      }
      ++i;
      continue;
    }
    if (c == ' ' || c == '\t' || c == '\r') {
      ++i;
      continue;
    }
    if (line_start && open.empty() && c == '[') {
      // A table header: its depth is its dotted parts, one more for an array of tables.
      std::size_t j = i + 1;
      header = text.substr(i, 2) == "[[" ? 2 : 1;
      if (header == 2) ++j;
      while (j < text.size() && text[j] != ']' && text[j] != '\n') {
        if (text[j] == '"' || text[j] == '\'') {
          j = skip_string(text, j);
          continue;
        }
        if (text[j] == '.') ++header;
        ++j;
      }
      note(header);
      i = j;
      line_start = false;
      in_key = false;  // the rest of the line is a comment or an error
      continue;
    }
    line_start = false;
    if (in_key) {
      if (c == '.') {
        ++key_dots;
        note(header + static_cast<int>(open.size()) + key_dots + 1);
      } else if (c == '=') {
        in_key = false;
        key_dots = 0;
      } else if (c == '}' && !open.empty()) {
        open.pop_back();  // an empty inline table
        in_key = false;
      }
      ++i;
      continue;
    }
    if (c == '[' || c == '{') {
      open.push_back(c);
      note(header + static_cast<int>(open.size()));
      if (c == '{') in_key = true;
    } else if ((c == ']' || c == '}') && !open.empty()) {
      open.pop_back();
    } else if (c == ',' && !open.empty() && open.back() == '{') {
      in_key = true;
    }
    ++i;
  }
  return deepest;
}

std::shared_ptr<cpptoml::table> read_toml_file(const std::filesystem::path& file,
                                               const std::string& role) {
  const std::string where = file.string();
  std::string text;
  try {
    text = read_input_file(file, role, kMaxTomlBytes);
  } catch (const std::runtime_error& e) {
    throw std::invalid_argument(e.what());
  }
  // Windows editors start UTF-8 files with a byte-order mark, which TOML does not expect.
  if (text.starts_with("\xEF\xBB\xBF")) text.erase(0, 3);
  if (text.find('\0') != std::string::npos) {
    throw std::invalid_argument(where + ": holds a NUL byte; a " + role + " is UTF-8 text");
  }
  if (const int depth = toml_nesting_depth(text); depth > kMaxTomlDepth) {
    throw std::invalid_argument(where + ": nests tables and arrays " + std::to_string(depth) +
                                " levels deep; a " + role + " needs at most a few (the limit is " +
                                std::to_string(kMaxTomlDepth) + ")");
  }
  std::istringstream in(text);
  try {
    return cpptoml::parser(in).parse();
  } catch (const cpptoml::parse_exception& e) {
    // cpptoml reads 3e-4 inside a list as an integer; the fix is a decimal point.
    const std::string what = e.what();
    const bool mixed = what.find("homogeneous") != std::string::npos;
    throw std::invalid_argument(where + ": not valid TOML: " + what +
                                (mixed ? " (write every number of a list with a decimal point, "
                                         "e.g. [3.0e-4, 1.0e-3], [1.0, 0.5])"
                                       : ""));
  } catch (const std::exception& e) {
    throw std::invalid_argument(where + ": not valid TOML (" + e.what() + ")");
  }
}

}  // namespace gladius
