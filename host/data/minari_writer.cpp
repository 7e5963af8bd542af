// save_minari: episodes -> the Minari 0.5 layout (data/main_data.hdf5 + data/metadata.json),
// readable by minari.load_dataset and h5py.
#include <hdf5.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include <nlohmann/json.hpp>

#include "gladius/dataset.hpp"
#include "host/data/hdf5_handle.hpp"
#include "host/data/hdf5_types.hpp"
#include "host/data/minari_spaces.hpp"

namespace gladius {
namespace {

namespace fs = std::filesystem;
using data_detail::Hdf5ErrorSilencer;
using data_detail::Hid;

// The Minari release whose layout this writes.
constexpr const char* kMinariVersion = "0.5.4";

[[noreturn]] void fail(const std::string& what) {
  throw std::runtime_error("save_minari: " + what);
}

// A failed HDF5 write of `file`: the system's reason when the call left one in errno (callers
// clear errno before the call), so a full disk reads as such.
[[noreturn]] void fail_write(const fs::path& file, const std::string& what) {
  const int error = errno;
  const bool full = error == ENOSPC || error == EDQUOT;
  fail(file.string() + ": " + what + " (" +
       (error != 0 ? std::string(std::strerror(error))
                   : std::string("the HDF5 library refused the write")) +
       (full ? ")" : "; is the disk full?)"));
}

// Removes a temporary file unless it was published by a rename, so a failed save leaves
// nothing half-written behind.
class TemporaryFile {
 public:
  explicit TemporaryFile(fs::path path) : path_(std::move(path)) {}
  TemporaryFile(const TemporaryFile&) = delete;
  TemporaryFile& operator=(const TemporaryFile&) = delete;
  ~TemporaryFile() {
    if (!published_) {
      std::error_code ec;
      fs::remove(path_, ec);
    }
  }
  const fs::path& path() const { return path_; }
  void publish_as(const fs::path& target) {
    std::error_code ec;
    fs::rename(path_, target, ec);
    if (ec)
      fail("cannot rename " + path_.string() + " to " + target.string() + ": " + ec.message());
    published_ = true;
  }

 private:
  fs::path path_;
  bool published_ = false;
};

void check_episodes(const std::vector<Episode>& episodes, const MinariMetadata& meta) {
  if (meta.obs_dim <= 0)
    fail("metadata.obs_dim is " + std::to_string(meta.obs_dim) + ", must be positive");
  if (meta.num_actions <= 0) {
    fail("metadata.num_actions is " + std::to_string(meta.num_actions) + ", must be positive");
  }
  for (const auto* bound : {&meta.obs_low, &meta.obs_high}) {
    if (!bound->empty() && bound->size() != static_cast<std::size_t>(meta.obs_dim)) {
      fail("metadata.obs_low/obs_high have " + std::to_string(bound->size()) +
           " entries, expected obs_dim = " + std::to_string(meta.obs_dim) + " (or none)");
    }
  }
  if (episodes.empty()) fail("no episodes to write; a Minari dataset needs at least one");
  // The same checks load_minari makes, so that what gladius writes gladius can read.
  std::int64_t steps = 0;
  for (std::size_t e = 0; e < episodes.size(); ++e) {
    const Episode& ep = episodes[e];
    const std::string where = "episode " + std::to_string(e) + " ";
    const auto t = static_cast<std::size_t>(ep.length());
    if (ep.observations.size() != (t + 1) * static_cast<std::size_t>(meta.obs_dim)) {
      fail(where + "observations has " + std::to_string(ep.observations.size()) +
           " values, expected (T + 1) x obs_dim = " + std::to_string(t + 1) + " x " +
           std::to_string(meta.obs_dim));
    }
    if (ep.rewards.size() != t || ep.terminations.size() != t || ep.truncations.size() != t) {
      fail(where + "rewards/terminations/truncations must have one entry per action (" +
           std::to_string(t) + ")");
    }
    for (std::size_t i = 0; i < ep.observations.size(); ++i) {
      if (!std::isfinite(ep.observations[i])) {
        fail(where + "observations value " + std::to_string(i) + " is not finite");
      }
    }
    for (std::size_t i = 0; i < t; ++i) {
      if (ep.actions[i] < 0 || ep.actions[i] >= meta.num_actions) {
        fail(where + "actions row " + std::to_string(i) + " is " + std::to_string(ep.actions[i]) +
             ", outside [0, " + std::to_string(meta.num_actions) + ")");
      }
      if (!std::isfinite(ep.rewards[i])) {
        fail(where + "rewards row " + std::to_string(i) + " is not finite");
      }
      if (ep.terminations[i] > 1 || ep.truncations[i] > 1) {
        fail(where + "row " + std::to_string(i) + ": terminations/truncations must be 0 or 1");
      }
      const bool ends = ep.terminations[i] != 0 || ep.truncations[i] != 0;
      if (ends != (i + 1 == t)) {
        fail(where + "row " + std::to_string(i) +
             (ends ? ": terminations/truncations end the episode before its last step"
                   : ": the last step is neither terminal nor truncated; an episode ends with "
                     "one of them set"));
      }
    }
    steps += ep.length();
  }
  if (steps == 0) fail("the episodes hold no steps; a dataset needs at least one transition");
}

void write_int64_attribute(const fs::path& file, hid_t object, const char* name,
                           std::int64_t value) {
  Hid space(H5Screate(H5S_SCALAR));
  errno = 0;
  Hid attr(H5Acreate2(object, name, H5T_STD_I64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT));
  if (!attr || H5Awrite(attr.get(), H5T_NATIVE_INT64, &value) < 0) {
    fail_write(file, std::string("cannot write attribute ") + name);
  }
}

// Chunked with an unlimited first dimension, as h5py creates them for minari, so minari can
// later append steps to an episode of a gladius-written dataset.
void write_dataset(const fs::path& file, hid_t group, const char* name, hid_t file_type,
                   hid_t memory_type, const std::vector<hsize_t>& dims, const void* data) {
  std::vector<hsize_t> max_dims = dims;
  max_dims[0] = H5S_UNLIMITED;
  std::vector<hsize_t> chunk = dims;
  chunk[0] = std::max<hsize_t>(dims[0], 1);
  Hid space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), max_dims.data()));
  Hid plist(H5Pcreate(H5P_DATASET_CREATE));
  if (!space || !plist ||
      H5Pset_chunk(plist.get(), static_cast<int>(chunk.size()), chunk.data()) < 0) {
    fail(std::string("cannot lay out dataset ") + name);
  }
  errno = 0;
  Hid dataset(
      H5Dcreate2(group, name, file_type, space.get(), H5P_DEFAULT, plist.get(), H5P_DEFAULT));
  if (!dataset) fail_write(file, std::string("cannot create dataset ") + name);
  if (dims[0] > 0 &&
      H5Dwrite(dataset.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0) {
    fail_write(file, std::string("cannot write dataset ") + name);
  }
}

// A seed above INT64_MAX is written as uint64, as h5py writes a Python int that large.
void write_seed_attribute(const fs::path& file, hid_t object, std::uint64_t seed) {
  if (seed <= static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
    write_int64_attribute(file, object, "seed", static_cast<std::int64_t>(seed));
    return;
  }
  Hid space(H5Screate(H5S_SCALAR));
  errno = 0;
  Hid attr(H5Acreate2(object, "seed", H5T_STD_U64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT));
  if (!attr || H5Awrite(attr.get(), H5T_NATIVE_UINT64, &seed) < 0) {
    fail_write(file, "cannot write attribute seed");
  }
}

void write_hdf5(const fs::path& path, const std::vector<Episode>& episodes, int obs_dim) {
  Hid file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
  if (!file) fail("cannot create " + path.string() + " (is the folder writable?)");
  const Hid bool_type = data_detail::make_h5py_bool_type();
  if (!bool_type) fail("cannot create the bool enum type");
  for (std::size_t e = 0; e < episodes.size(); ++e) {
    const Episode& ep = episodes[e];
    const std::string name = "episode_" + std::to_string(e);
    errno = 0;
    Hid group(H5Gcreate2(file.get(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    if (!group) fail_write(path, "cannot create group " + name);
    // The attributes minari's HDF5Storage.update_episodes writes, in its order.
    write_int64_attribute(path, group.get(), "id", static_cast<std::int64_t>(e));
    if (ep.seed) write_seed_attribute(path, group.get(), *ep.seed);
    write_int64_attribute(path, group.get(), "total_steps", ep.length());
    const auto t = static_cast<hsize_t>(ep.length());
    write_dataset(path, group.get(), "observations", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT,
                  {t + 1, static_cast<hsize_t>(obs_dim)}, ep.observations.data());
    write_dataset(path, group.get(), "actions", H5T_STD_I64LE, H5T_NATIVE_INT64, {t},
                  ep.actions.data());
    write_dataset(path, group.get(), "rewards", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {t},
                  ep.rewards.data());
    write_dataset(path, group.get(), "terminations", bool_type.get(), bool_type.get(), {t},
                  ep.terminations.data());
    write_dataset(path, group.get(), "truncations", bool_type.get(), bool_type.get(), {t},
                  ep.truncations.data());
    // Minari stores each step's info dict here; the environments gladius ports return none, so
    // it is empty, as minari writes it for them.
    errno = 0;
    Hid infos(H5Gcreate2(group.get(), "infos", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    if (!infos) fail_write(path, "cannot create group " + name + "/infos");
  }
  errno = 0;
  if (file.close() < 0) fail_write(path, "cannot finish writing the file");
}

std::string metadata_text(const std::vector<Episode>& episodes, const MinariMetadata& meta,
                          double dataset_size_mb) {
  std::int64_t steps = 0;
  double return_sum = 0;
  for (const Episode& ep : episodes) {
    steps += ep.length();
    for (double r : ep.rewards) return_sum += r;
  }
  // The keys minari.create_dataset_from_buffers writes, in its order, and in its spelling
  // (Python's json.dump), so the file reads as one minari wrote; optional ones only when given.
  nlohmann::ordered_json j;
  j["total_episodes"] = static_cast<std::int64_t>(episodes.size());
  j["total_steps"] = steps;
  j["data_format"] = "hdf5";
  j["jpeg_encoding"] = true;  // Minari's default; it applies to image spaces only
  j["observation_space"] =
      data_detail::serialize_box_space(meta.obs_dim, meta.obs_low, meta.obs_high);
  j["action_space"] = data_detail::serialize_discrete_space(meta.num_actions);
  if (meta.env_id.empty()) {
    j["env_spec"] = nullptr;
  } else {
    j["env_spec"] = data_detail::env_spec_json(meta.env_id);
  }
  j["dataset_id"] = meta.dataset_id;
  if (!meta.code_permalink.empty()) j["code_permalink"] = meta.code_permalink;
  if (!meta.author.empty()) j["author"] = meta.author;
  if (!meta.author_email.empty()) j["author_email"] = meta.author_email;
  if (!meta.algorithm_name.empty()) j["algorithm_name"] = meta.algorithm_name;
  if (!meta.description.empty()) j["description"] = meta.description;
  j["minari_version"] = kMinariVersion;
  j["dataset_size"] = dataset_size_mb;
  // gladius's own, beside Minari's (Minari ignores keys it does not know). Recomputed rather
  // than copied from `meta`, so it always describes the episodes written.
  j["mean_episode_return"] = return_sum / static_cast<double>(episodes.size());
  return data_detail::python_json_dumps(j);
}

}  // namespace

void save_minari(const fs::path& dataset_dir, const std::vector<Episode>& episodes,
                 const MinariMetadata& metadata) {
  check_episodes(episodes, metadata);
  const fs::path data_dir = dataset_dir / "data";
  std::error_code ec;
  fs::create_directories(data_dir, ec);
  if (ec) fail("cannot create " + data_dir.string() + ": " + ec.message());

  const Hdf5ErrorSilencer quiet;
  // Both files are complete on disk before either is renamed into place, so a failure leaves
  // the folder as it was.
  TemporaryFile hdf5(data_dir / "main_data.hdf5.partial");
  write_hdf5(hdf5.path(), episodes, metadata.obs_dim);
  const double size_mb =
      std::round(static_cast<double>(fs::file_size(hdf5.path(), ec)) / 1e5) / 10.0;

  TemporaryFile json(data_dir / "metadata.json.partial");
  {
    std::ofstream out(json.path(), std::ios::binary | std::ios::trunc);
    out << metadata_text(episodes, metadata, ec ? 0.0 : size_mb);
    out.close();
    if (!out) {
      fail("cannot write " + json.path().string() + " (" + std::strerror(errno) +
           "; is the disk full?)");
    }
  }
  hdf5.publish_as(data_dir / "main_data.hdf5");
  json.publish_as(data_dir / "metadata.json");
}

}  // namespace gladius
