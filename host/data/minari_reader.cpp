// load_minari: Minari 0.5 / 0.4 HDF5 datasets -> validated flat transitions.
//
// Everything a file says is checked before it is used, because datasets come from other tools
// and other people: a defect must surface here as one message naming file, episode, field and
// row, not later as a NaN loss or an out-of-bounds gather on the GPU.
#include <hdf5.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "gladius/dataset.hpp"
#include "host/data/hdf5_handle.hpp"
#include "host/data/minari_spaces.hpp"

namespace gladius {
namespace {

namespace fs = std::filesystem;
using data_detail::Hdf5ErrorSilencer;
using data_detail::Hid;
using nlohmann::json;

constexpr const char* kMainFile = "main_data.hdf5";
constexpr const char* kMetadataFile = "metadata.json";

[[noreturn]] void fail(const std::string& file, const std::string& where, const std::string& what) {
  throw std::runtime_error(file + ": " + (where.empty() ? "" : where + ": ") + what);
}

std::string shape_string(const std::vector<hsize_t>& dims) {
  std::string out = "(";
  for (std::size_t i = 0; i < dims.size(); ++i) {
    if (i > 0) out += ", ";
    out += std::to_string(dims[i]);
  }
  return out + (dims.size() == 1 ? ",)" : ")");
}

// numpy's spelling for non-finite values (what a Python user sees printing the array).
std::string value_string(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return data_detail::python_float_repr(v);
}

// Where the HDF5 file and its metadata are, for the three path forms load_minari accepts.
struct Location {
  fs::path hdf5;
  fs::path metadata;  // may not exist: Minari 0.4 keeps metadata in root attributes
};

Location locate(const fs::path& path) {
  std::error_code ec;
  const std::string shown = path.string();
  if (!fs::exists(path, ec)) {
    throw std::runtime_error(shown +
                             ": does not exist; pass a Minari dataset folder, its data/ "
                             "folder, or its data/main_data.hdf5");
  }
  if (fs::is_directory(path, ec)) {
    for (const fs::path& dir : {path, path / "data"}) {
      if (fs::is_regular_file(dir / kMainFile, ec)) {
        return {dir / kMainFile, dir / kMetadataFile};
      }
    }
    throw std::runtime_error(shown + ": holds no " + kMainFile +
                             " (looked in it and in its data/ "
                             "folder); pass a Minari dataset folder");
  }
  return {path, path.parent_path() / kMetadataFile};
}

// Dataset-level facts, from metadata.json (0.5) or the root attributes (0.4).
struct RawMetadata {
  std::string origin;  // the file they came from, for messages
  std::string observation_space, action_space;
  std::optional<std::int64_t> total_episodes, total_steps;
  std::optional<std::string> dataset_id;
  json env_spec;  // null when absent
};

std::optional<std::int64_t> metadata_integer(const json& meta, const char* key,
                                             const std::string& origin) {
  if (!meta.contains(key) || meta[key].is_null()) return std::nullopt;
  if (!meta[key].is_number_integer()) {
    fail(origin, key, "expected an integer, found " + meta[key].dump());
  }
  return meta[key].get<std::int64_t>();
}

RawMetadata read_metadata_json(const fs::path& path) {
  RawMetadata raw;
  raw.origin = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(raw.origin, "", "cannot be opened for reading");
  std::ostringstream text;
  text << in.rdbuf();
  const json meta = data_detail::parse_python_json(text.str(), raw.origin);
  if (!meta.is_object()) fail(raw.origin, "", "is not a JSON object");
  for (const char* key : {"observation_space", "action_space"}) {
    if (!meta.contains(key)) {
      fail(raw.origin, key, "is missing; Minari writes the serialised space here");
    }
    if (!meta[key].is_string()) {
      fail(raw.origin, key, "must be a string holding the serialised space (Minari's format)");
    }
  }
  raw.observation_space = meta["observation_space"].get<std::string>();
  raw.action_space = meta["action_space"].get<std::string>();
  raw.total_episodes = metadata_integer(meta, "total_episodes", raw.origin);
  raw.total_steps = metadata_integer(meta, "total_steps", raw.origin);
  if (meta.contains("dataset_id") && meta["dataset_id"].is_string()) {
    raw.dataset_id = meta["dataset_id"].get<std::string>();
  }
  if (meta.contains("env_spec")) raw.env_spec = meta["env_spec"];
  return raw;
}

// HDF5 attribute access on an open object; nullopt when the attribute does not exist.
class AttributeReader {
 public:
  AttributeReader(hid_t object, std::string file, std::string where)
      : object_(object), file_(std::move(file)), where_(std::move(where)) {}

  std::optional<std::string> string(const char* name) const {
    Hid attr = open(name);
    if (!attr) return std::nullopt;
    Hid type(H5Aget_type(attr.get()));
    if (H5Tget_class(type.get()) != H5T_STRING) {
      fail(file_, label(name),
           "is " + data_detail::hdf5_type_name(type.get()) + ", expected a string");
    }
    if (H5Tis_variable_str(type.get()) > 0) {
      Hid mem(H5Tcopy(H5T_C_S1));
      H5Tset_size(mem.get(), H5T_VARIABLE);
      H5Tset_cset(mem.get(), H5Tget_cset(type.get()));
      char* value = nullptr;
      if (H5Aread(attr.get(), mem.get(), &value) < 0 || value == nullptr) {
        fail(file_, label(name), "cannot be read");
      }
      std::string out(value);
      H5free_memory(value);
      return out;
    }
    const std::size_t size = H5Tget_size(type.get());
    std::string out(size, '\0');
    if (H5Aread(attr.get(), type.get(), out.data()) < 0) fail(file_, label(name), "cannot be read");
    out.resize(out.find('\0') == std::string::npos ? size : out.find('\0'));
    return out;
  }

  std::optional<std::int64_t> integer(const char* name) const {
    Hid attr = open(name);
    if (!attr) return std::nullopt;
    Hid type(H5Aget_type(attr.get()));
    Hid space(H5Aget_space(attr.get()));
    if (H5Tget_class(type.get()) != H5T_INTEGER || H5Sget_simple_extent_npoints(space.get()) != 1) {
      fail(file_, label(name),
           "is " + data_detail::hdf5_type_name(type.get()) + ", expected one integer");
    }
    std::int64_t value = 0;
    if (H5Aread(attr.get(), H5T_NATIVE_INT64, &value) < 0)
      fail(file_, label(name), "cannot be read");
    return value;
  }

 private:
  Hid open(const char* name) const {
    if (H5Aexists(object_, name) <= 0) return Hid();
    Hid attr(H5Aopen(object_, name, H5P_DEFAULT));
    if (!attr) fail(file_, label(name), "cannot be opened");
    return attr;
  }
  std::string label(const char* name) const {
    return (where_.empty() ? std::string("root") : where_) + " attribute " + name;
  }

  hid_t object_;
  std::string file_;
  std::string where_;
};

RawMetadata read_root_attributes(hid_t file, const std::string& file_label,
                                 const fs::path& metadata_path) {
  AttributeReader attrs(file, file_label, "");
  RawMetadata raw;
  raw.origin = file_label;
  auto obs = attrs.string("observation_space");
  auto act = attrs.string("action_space");
  if (!obs || !act) {
    fail(file_label, "",
         "has no " + metadata_path.filename().string() +
             " beside it (Minari 0.5) and no "
             "observation_space/action_space root attributes (Minari 0.4); without them the action "
             "count and observation size are unknown");
  }
  raw.observation_space = *obs;
  raw.action_space = *act;
  raw.total_episodes = attrs.integer("total_episodes");
  raw.total_steps = attrs.integer("total_steps");
  raw.dataset_id = attrs.string("dataset_id");
  if (auto spec = attrs.string("env_spec")) raw.env_spec = *spec;
  return raw;
}

// "episode_12" -> 12; nullopt for names that are not episodes.
std::optional<std::int64_t> episode_index(const std::string& name) {
  constexpr std::string_view prefix = "episode_";
  if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) {
    return std::nullopt;
  }
  std::int64_t index = 0;
  const char* first = name.data() + prefix.size();
  const char* last = name.data() + name.size();
  const auto [end, ec] = std::from_chars(first, last, index);
  if (ec != std::errc() || end != last || index < 0) return std::nullopt;
  return index;
}

// Root links named episode_<i>, in numeric order: HDF5 lists links by name, which would put
// episode_10 before episode_2.
std::vector<std::pair<std::int64_t, std::string>> list_episodes(hid_t file,
                                                                const std::string& file_label) {
  H5G_info_t info;
  if (H5Gget_info(file, &info) < 0) fail(file_label, "", "its root group cannot be listed");
  std::vector<std::pair<std::int64_t, std::string>> episodes;
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    const ssize_t length =
        H5Lget_name_by_idx(file, ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
    if (length < 0) fail(file_label, "", "a root link name cannot be read");
    std::string name(static_cast<std::size_t>(length) + 1, '\0');
    H5Lget_name_by_idx(file, ".", H5_INDEX_NAME, H5_ITER_INC, i, name.data(), name.size(),
                       H5P_DEFAULT);
    name.resize(static_cast<std::size_t>(length));
    if (auto index = episode_index(name)) episodes.emplace_back(*index, name);
  }
  std::sort(episodes.begin(), episodes.end());
  for (std::size_t i = 1; i < episodes.size(); ++i) {
    if (episodes[i].first == episodes[i - 1].first) {
      fail(file_label, episodes[i].second,
           "has the same episode index as " + episodes[i - 1].second);
    }
  }
  return episodes;
}

// One dataset of an episode group, opened and described.
struct Field {
  Hid dataset;
  Hid type;
  std::vector<hsize_t> dims;
  std::string where;  // "episode_3/actions"
  H5T_class_t type_class = H5T_NO_CLASS;
  std::string dtype;
};

class EpisodeReader {
 public:
  EpisodeReader(std::string file_label, int obs_dim, int num_actions)
      : file_(std::move(file_label)), obs_dim_(obs_dim), num_actions_(num_actions) {}

  Episode read(hid_t file, const std::string& name) const {
    Hid group(H5Oopen(file, name.c_str(), H5P_DEFAULT));
    if (!group) fail(file_, name, "cannot be opened");
    if (H5Iget_type(group.get()) != H5I_GROUP) {
      fail(file_, name, "is not a group; a Minari episode is a group of datasets");
    }
    Field obs = open(group.get(), name, "observations");
    Field act = open(group.get(), name, "actions");
    Field rew = open(group.get(), name, "rewards");
    Field term = open(group.get(), name, "terminations");
    Field trunc = open(group.get(), name, "truncations");

    check_observation_layout(obs);
    if (act.type_class != H5T_INTEGER) {
      fail(file_, act.where,
           "has dtype " + act.dtype +
               "; Discrete actions must be integers "
               "(Minari writes int64)");
    }
    if (rew.type_class != H5T_FLOAT && rew.type_class != H5T_INTEGER) {
      fail(file_, rew.where, "has dtype " + rew.dtype + "; rewards must be numbers (float64)");
    }
    for (const Field* flag : {&term, &trunc}) {
      if (!data_detail::is_h5py_bool(flag->type.get()) && flag->type_class != H5T_INTEGER) {
        fail(file_, flag->where,
             "has dtype " + flag->dtype +
                 "; flags must be bool (h5py's "
                 "FALSE/TRUE enum) or 0/1 integers");
      }
    }
    for (const Field* f : {&act, &rew, &term, &trunc}) {
      if (f->dims.size() != 1) {
        fail(file_, f->where,
             "has shape " + shape_string(f->dims) +
                 ", expected (T,): one "
                 "entry per step");
      }
    }

    const hsize_t steps = act.dims[0];
    if (obs.dims[0] != steps + 1) {
      fail(file_, obs.where,
           "has " + std::to_string(obs.dims[0]) + " rows but actions has " + std::to_string(steps) +
               "; Minari stores T + 1 = " + std::to_string(steps + 1) + " observations for T = " +
               std::to_string(steps) + " steps (the last is the final next state)");
    }
    for (const Field* f : {&rew, &term, &trunc}) {
      if (f->dims[0] != steps) {
        fail(file_, f->where,
             "has " + std::to_string(f->dims[0]) + " rows but actions has " +
                 std::to_string(steps) + "; both hold one entry per step");
      }
    }
    if (auto total = AttributeReader(group.get(), file_, name).integer("total_steps")) {
      if (*total != static_cast<std::int64_t>(steps)) {
        fail(
            file_, name + " attribute total_steps",
            "is " + std::to_string(*total) + " but actions has " + std::to_string(steps) + " rows");
      }
    }

    Episode ep;
    ep.observations = read_observations(obs);
    ep.actions = read_actions(act);
    ep.rewards = read_rewards(rew);
    ep.terminations = read_flags(term);
    ep.truncations = read_flags(trunc);
    return ep;
  }

 private:
  Field open(hid_t group, const std::string& episode, const char* name) const {
    Field f;
    f.where = episode + "/" + name;
    if (H5Lexists(group, name, H5P_DEFAULT) <= 0) {
      fail(file_, f.where,
           "is missing; a Minari episode needs observations, actions, rewards, "
           "terminations and truncations");
    }
    f.dataset = Hid(H5Oopen(group, name, H5P_DEFAULT));
    if (!f.dataset) fail(file_, f.where, "cannot be opened");
    if (H5Iget_type(f.dataset.get()) != H5I_DATASET) {
      fail(file_, f.where,
           "is a group, not an array (a Dict or Tuple space?); gladius reads a "
           "Box observation space and a Discrete action space");
    }
    f.type = Hid(H5Dget_type(f.dataset.get()));
    f.type_class = H5Tget_class(f.type.get());
    f.dtype = data_detail::hdf5_type_name(f.type.get());
    Hid space(H5Dget_space(f.dataset.get()));
    const int rank = H5Sget_simple_extent_ndims(space.get());
    if (rank < 0) fail(file_, f.where, "has an unreadable shape");
    f.dims.resize(static_cast<std::size_t>(rank));
    H5Sget_simple_extent_dims(space.get(), f.dims.data(), nullptr);
    return f;
  }

  void check_observation_layout(const Field& obs) const {
    const std::size_t bytes = H5Tget_size(obs.type.get());
    if (obs.type_class != H5T_FLOAT || (bytes != 4 && bytes != 8)) {
      fail(file_, obs.where,
           "has dtype " + obs.dtype +
               "; gladius reads float32 or float64 "
               "observations (a Box space)");
    }
    if (obs.dims.size() != 2 || obs.dims[1] != static_cast<hsize_t>(obs_dim_)) {
      fail(file_, obs.where,
           "has shape " + shape_string(obs.dims) +
               " but the observation space "
               "is Box shape [" +
               std::to_string(obs_dim_) +
               "], so it must be (T + "
               "1, " +
               std::to_string(obs_dim_) + ")");
    }
  }

  template <class T>
  std::vector<T> read_as(const Field& f, hid_t memory_type) const {
    std::size_t count = 1;
    for (hsize_t d : f.dims) count *= static_cast<std::size_t>(d);
    std::vector<T> values(count);
    if (count > 0 &&
        H5Dread(f.dataset.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0) {
      fail(file_, f.where, "cannot be read (" + f.dtype + " data; is the file truncated?)");
    }
    return values;
  }

  std::string cell(const Field& f, std::size_t i) const {
    const auto d = static_cast<std::size_t>(obs_dim_);
    return f.where + " row " + std::to_string(i / d) + " column " + std::to_string(i % d);
  }

  std::vector<float> read_observations(const Field& obs) const {
    if (H5Tget_size(obs.type.get()) == 4) {
      std::vector<float> values = read_as<float>(obs, H5T_NATIVE_FLOAT);
      for (std::size_t i = 0; i < values.size(); ++i) {
        if (!std::isfinite(values[i])) {
          fail(file_, cell(obs, i),
               "value " + value_string(values[i]) + " is not finite; observations must be finite");
        }
      }
      return values;
    }
    const std::vector<double> wide = read_as<double>(obs, H5T_NATIVE_DOUBLE);
    std::vector<float> values(wide.size());
    for (std::size_t i = 0; i < wide.size(); ++i) {
      if (!std::isfinite(wide[i])) {
        fail(file_, cell(obs, i),
             "value " + value_string(wide[i]) + " is not finite; observations must be finite");
      }
      values[i] = static_cast<float>(wide[i]);
      if (!std::isfinite(values[i])) {
        fail(file_, cell(obs, i),
             "float64 value " + value_string(wide[i]) +
                 " does not fit float32, which gladius trains in");
      }
    }
    return values;
  }

  std::vector<std::int64_t> read_actions(const Field& act) const {
    std::vector<std::int64_t> values = read_as<std::int64_t>(act, H5T_NATIVE_INT64);
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (values[i] < 0 || values[i] >= num_actions_) {
        const std::string n = std::to_string(num_actions_);
        fail(file_, act.where + " row " + std::to_string(i),
             "action " + std::to_string(values[i]) + " is outside [0, " + n +
                 ") (the action space is Discrete(" + n + "))");
      }
    }
    return values;
  }

  std::vector<double> read_rewards(const Field& rew) const {
    std::vector<double> values = read_as<double>(rew, H5T_NATIVE_DOUBLE);
    for (std::size_t i = 0; i < values.size(); ++i) {
      const std::string where = rew.where + " row " + std::to_string(i);
      if (!std::isfinite(values[i])) {
        fail(file_, where, "reward " + value_string(values[i]) + " is not finite");
      }
      if (!std::isfinite(static_cast<float>(values[i]))) {
        fail(
            file_, where,
            "reward " + value_string(values[i]) + " does not fit float32, which gladius trains in");
      }
    }
    return values;
  }

  std::vector<std::uint8_t> read_flags(const Field& flag) const {
    std::vector<std::int64_t> values;
    if (flag.type_class == H5T_ENUM) {
      // HDF5 converts enums only to enums, so read the bytes under the enum's own native type.
      Hid native(H5Tget_native_type(flag.type.get(), H5T_DIR_DEFAULT));
      const std::vector<std::int8_t> raw = read_as<std::int8_t>(flag, native.get());
      values.assign(raw.begin(), raw.end());
    } else {
      values = read_as<std::int64_t>(flag, H5T_NATIVE_INT64);
    }
    std::vector<std::uint8_t> out(values.size());
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (values[i] != 0 && values[i] != 1) {
        fail(file_, flag.where + " row " + std::to_string(i),
             "value " + std::to_string(values[i]) + " is not a bool (0 or 1)");
      }
      out[i] = static_cast<std::uint8_t>(values[i]);
    }
    return out;
  }

  std::string file_;
  int obs_dim_;
  int num_actions_;
};

}  // namespace

Dataset load_minari(const fs::path& path, MinariMetadata* metadata) {
  const Location where = locate(path);
  const std::string file_label = where.hdf5.string();
  const Hdf5ErrorSilencer quiet;

  if (H5Fis_hdf5(where.hdf5.c_str()) <= 0) {
    fail(file_label, "", "is not an HDF5 file (a Minari dataset keeps its episodes in HDF5)");
  }
  Hid file(H5Fopen(where.hdf5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  if (!file) fail(file_label, "", "cannot be opened (is it truncated or still being written?)");

  std::error_code ec;
  const RawMetadata raw = fs::is_regular_file(where.metadata, ec)
                              ? read_metadata_json(where.metadata)
                              : read_root_attributes(file.get(), file_label, where.metadata);
  const data_detail::BoxSpace box =
      data_detail::parse_box_space(raw.observation_space, raw.origin + ": observation_space");
  const int num_actions =
      data_detail::parse_discrete_space(raw.action_space, raw.origin + ": action_space");

  const auto names = list_episodes(file.get(), file_label);
  if (names.empty()) {
    fail(file_label, "", "holds no episodes (no episode_<i> groups); there is nothing to train on");
  }
  if (raw.total_episodes && *raw.total_episodes != static_cast<std::int64_t>(names.size())) {
    fail(raw.origin, "total_episodes",
         "is " + std::to_string(*raw.total_episodes) + " but " + file_label + " holds " +
             std::to_string(names.size()) + " episodes; the dataset is incomplete or mixed up");
  }

  const EpisodeReader reader(file_label, box.dim, num_actions);
  std::vector<Episode> episodes;
  episodes.reserve(names.size());
  std::int64_t steps = 0;
  double return_sum = 0;
  for (const auto& [index, name] : names) {
    episodes.push_back(reader.read(file.get(), name));
    steps += episodes.back().length();
    for (double r : episodes.back().rewards) return_sum += r;
  }
  if (steps == 0) {
    fail(file_label, "",
         "its " + std::to_string(names.size()) +
             " episode(s) hold no steps (every actions array is empty); there is nothing to "
             "train on");
  }
  if (raw.total_steps && *raw.total_steps != steps) {
    fail(raw.origin, "total_steps",
         "is " + std::to_string(*raw.total_steps) + " but the episodes in " + file_label +
             " hold " + std::to_string(steps) + " steps; the dataset is incomplete or mixed up");
  }

  Dataset data;
  try {
    data = flatten_episodes(episodes, box.dim, num_actions);
  } catch (const std::invalid_argument& e) {
    fail(file_label, "", e.what());  // unreachable after the checks above; kept as a net
  }

  if (metadata != nullptr) {
    MinariMetadata m;
    if (raw.dataset_id) m.dataset_id = *raw.dataset_id;
    m.env_id = data_detail::env_id_from_env_spec(raw.env_spec, raw.origin + ": env_spec");
    m.obs_dim = box.dim;
    m.num_actions = num_actions;
    m.total_episodes = static_cast<std::int64_t>(episodes.size());
    m.total_steps = steps;
    m.mean_episode_return = return_sum / static_cast<double>(episodes.size());
    m.obs_low = box.low;
    m.obs_high = box.high;
    *metadata = std::move(m);
  }
  return data;
}

}  // namespace gladius
