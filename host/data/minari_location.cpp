// Where Minari datasets live on disk: the local root minari.load_dataset(id) reads, dataset ids,
// and what a command's --dataset names (a path, or an id under that root).
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "gladius/dataset.hpp"
#include "host/core/atomic_file.hpp"

namespace gladius {
namespace {

namespace fs = std::filesystem;

constexpr const char* kNamespaceMetadata = "namespace_metadata.json";

bool is_id_character(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '-';
}

// "a/b/name-v0" -> {"a", "b", "name-v0"}.
std::vector<std::string> id_parts(const std::string& id) {
  std::vector<std::string> parts;
  std::size_t begin = 0;
  while (true) {
    const std::size_t slash = id.find('/', begin);
    parts.push_back(
        id.substr(begin, slash == std::string::npos ? std::string::npos : slash - begin));
    if (slash == std::string::npos) return parts;
    begin = slash + 1;
  }
}

// The reason `id` is not a Minari dataset id, or "" when it is one. Minari's DATASET_ID_RE
// (minari/dataset/minari_dataset.py) with ASCII word characters and no empty namespace part, so
// that an id is also a relative path that stays under the datasets folder.
std::string id_problem(const std::string& id) {
  if (id.empty()) return "it is empty";
  for (const std::string& part : id_parts(id)) {
    if (part.empty()) return "it has an empty part between slashes";
    for (char c : part) {
      if (!is_id_character(c)) {
        return std::string("it holds the character '") + c +
               "'; ids are made of letters, digits, '_', '-' and '/'";
      }
    }
  }
  const std::size_t v = id.rfind("-v");
  const bool versioned = v != std::string::npos && v + 2 < id.size() && v > 0 && id[v - 1] != '/' &&
                         id.find_first_not_of("0123456789", v + 2) == std::string::npos;
  if (!versioned) return "it does not end in a version such as -v0";
  return "";
}

}  // namespace

fs::path minari_datasets_path() {
  const char* configured = std::getenv("MINARI_DATASETS_PATH");
  if (configured != nullptr && *configured != '\0') return fs::path(configured);
  const char* home = std::getenv("HOME");
  if (home == nullptr || *home == '\0') {
    throw std::runtime_error(
        "cannot tell where Minari datasets live: neither MINARI_DATASETS_PATH nor HOME is set");
  }
  return fs::path(home) / ".minari" / "datasets";
}

void check_minari_dataset_id(const std::string& id) {
  const std::string problem = id_problem(id);
  if (!problem.empty()) {
    throw std::invalid_argument("'" + id + "' is not a Minari dataset id (" + problem +
                                "); ids read [namespace/]name-v<version>, e.g. "
                                "gladius/cartpole/ppo-mixed-v0");
  }
}

fs::path resolve_minari_dataset(const std::string& path_or_id) {
  std::error_code ec;
  // A path that exists wins, so a folder that happens to look like an id is still read as
  // the folder it is.
  if (fs::exists(path_or_id, ec)) return path_or_id;
  const std::string where_path = "'" + path_or_id + "' is not a file or folder (looked at " +
                                 fs::absolute(path_or_id, ec).string() + ")";
  const std::string problem = id_problem(path_or_id);
  if (!problem.empty()) {
    throw std::runtime_error(where_path + ", nor a Minari dataset id (" + problem +
                             "); pass a Minari dataset folder, its data/ folder or its "
                             "main_data.hdf5, or the id of a local Minari dataset");
  }
  const fs::path root = minari_datasets_path();
  const fs::path candidate = root / path_or_id;
  if (fs::exists(candidate / "data", ec)) return candidate;
  throw std::runtime_error(where_path + ", and no Minari dataset has that id in " + root.string() +
                           " (looked for " + (candidate / "data").string() +
                           "; MINARI_DATASETS_PATH sets where ids are looked up)");
}

void write_minari_namespaces(const fs::path& root, const std::string& id) {
  check_minari_dataset_id(id);
  const std::vector<std::string> parts = id_parts(id);
  fs::path dir = root;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    dir /= parts[i];
    std::error_code ec;
    if (!fs::exists(dir / kNamespaceMetadata, ec)) {
      write_file_atomically(dir / kNamespaceMetadata, "{}");
    }
  }
}

}  // namespace gladius
