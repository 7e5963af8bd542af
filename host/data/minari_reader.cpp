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
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "gladius/dataset.hpp"
#include "host/core/input_file.hpp"
#include "host/data/hdf5_global_heap.hpp"
#include "host/data/hdf5_handle.hpp"
#include "host/data/hdf5_object_header_check.hpp"
#include "host/data/hdf5_storage.hpp"
#include "host/data/hdf5_types.hpp"
#include "host/data/hdf5_vlen_reference.hpp"
#include "host/data/minari_spaces.hpp"

namespace gladius {
namespace {

namespace fs = std::filesystem;
using data_detail::Hdf5ErrorSilencer;
using data_detail::Hid;
using data_detail::StorageBudget;
using nlohmann::json;

constexpr const char* kMainFile = "main_data.hdf5";
constexpr const char* kMetadataFile = "metadata.json";
// metadata.json holds a few KB of text; anything near this limit is not Minari's.
constexpr std::uintmax_t kMaxMetadataBytes = std::uintmax_t{64} << 20;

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
      // exists, not is_regular_file: a main_data.hdf5 that is a FIFO or a directory is refused
      // by name (check_input_file) rather than reported missing.
      if (fs::exists(dir / kMainFile, ec)) {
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
    fail(origin, key, "expected an integer, found " + data_detail::json_excerpt(meta[key]));
  }
  if (meta[key].is_number_unsigned() &&
      meta[key].get<std::uint64_t>() >
          static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
    fail(origin, key, "is " + meta[key].dump() + ", too large for a count");
  }
  return meta[key].get<std::int64_t>();
}

RawMetadata read_metadata_json(const fs::path& path) {
  RawMetadata raw;
  raw.origin = path.string();
  const std::string text = read_input_file(path, "Minari metadata file", kMaxMetadataBytes);
  const json meta = data_detail::parse_python_json(text, raw.origin);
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

// HDF5 attribute access on an open object; nullopt when the attribute does not exist. Every
// attribute is checked to be one value of the expected type before it is read: HDF5 writes as
// many elements as the attribute's dataspace holds, at the size its datatype claims.
class AttributeReader {
 public:
  // `heap` (with the file's base address and address size) is what variable-length strings
  // are checked against before HDF5 reads them.
  AttributeReader(hid_t object, std::string file, std::string where, std::uintmax_t file_bytes,
                  const data_detail::GlobalHeapIndex& heap, std::uint64_t base,
                  std::size_t address_bytes)
      : object_(object),
        file_(std::move(file)),
        where_(std::move(where)),
        file_bytes_(file_bytes),
        heap_(heap),
        base_(base),
        address_bytes_(address_bytes) {}

  std::optional<std::string> string(const char* name) const {
    Hid attr = open(name);
    if (!attr) return std::nullopt;
    Hid type(H5Aget_type(attr.get()));
    if (H5Tget_class(type.get()) != H5T_STRING) {
      fail(file_, label(name),
           "is " + data_detail::hdf5_type_name(type.get()) + ", expected a string");
    }
    check_single_value(attr.get(), name, "one string");
    if (H5Tis_variable_str(type.get()) > 0) {
      check_heap_reference(attr.get(), name);
      Hid mem(H5Tcopy(H5T_C_S1));
      const H5T_cset_t cset = H5Tget_cset(type.get());
      if (!mem || H5Tset_size(mem.get(), H5T_VARIABLE) < 0 ||
          (cset != H5T_CSET_ASCII && cset != H5T_CSET_UTF8) || H5Tset_cset(mem.get(), cset) < 0) {
        fail(file_, label(name), "is a string in an unknown character set; expected UTF-8");
      }
      char* value = nullptr;
      if (H5Aread(attr.get(), mem.get(), &value) < 0 || value == nullptr) {
        fail(file_, label(name), "cannot be read");
      }
      std::string out(value);
      H5free_memory(value);
      return out;
    }
    const std::size_t size = H5Tget_size(type.get());
    if (size == 0 || size > file_bytes_) {
      fail(file_, label(name),
           "claims a " + std::to_string(size) + "-byte string in a " + std::to_string(file_bytes_) +
               "-byte file (is the file corrupt?)");
    }
    std::string out(size, '\0');
    if (H5Aread(attr.get(), type.get(), out.data()) < 0) fail(file_, label(name), "cannot be read");
    out.resize(out.find('\0') == std::string::npos ? size : out.find('\0'));
    return out;
  }

  std::optional<std::int64_t> integer(const char* name) const {
    Hid attr = open(name);
    if (!attr) return std::nullopt;
    Hid type(H5Aget_type(attr.get()));
    if (!data_detail::is_standard_integer(type.get())) {
      fail(file_, label(name),
           "is " + data_detail::hdf5_type_name(type.get()) + ", expected one integer");
    }
    check_single_value(attr.get(), name, "one integer");
    if (H5Tget_sign(type.get()) == H5T_SGN_NONE && H5Tget_size(type.get()) == 8) {
      std::uint64_t value = 0;
      if (H5Aread(attr.get(), H5T_NATIVE_UINT64, &value) < 0) {
        fail(file_, label(name), "cannot be read");
      }
      if (value > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
        fail(file_, label(name), "is " + std::to_string(value) + ", too large for a count");
      }
      return static_cast<std::int64_t>(value);
    }
    std::int64_t value = 0;
    if (H5Aread(attr.get(), H5T_NATIVE_INT64, &value) < 0) {
      fail(file_, label(name), "cannot be read");
    }
    return value;
  }

 private:
  Hid open(const char* name) const {
    if (H5Aexists(object_, name) <= 0) return Hid();
    Hid attr(H5Aopen(object_, name, H5P_DEFAULT));
    if (!attr) fail(file_, label(name), "cannot be opened");
    return attr;
  }
  void check_single_value(hid_t attr, const char* name, const char* expected) const {
    Hid space(H5Aget_space(attr));
    const H5S_class_t kind = H5Sget_simple_extent_type(space.get());
    if ((kind != H5S_SCALAR && kind != H5S_SIMPLE) ||
        H5Sget_simple_extent_npoints(space.get()) != 1) {
      fail(file_, label(name),
           "holds " + std::to_string(H5Sget_simple_extent_npoints(space.get())) +
               " values, expected " + expected);
    }
  }
  // The string's stored reference must name a heap object of exactly its length: HDF5 sizes
  // its buffer by the one and copies the other.
  void check_heap_reference(hid_t attr, const char* name) const {
    const auto reference = data_detail::read_vlen_reference(attr, address_bytes_);
    if (!reference) fail(file_, label(name), "cannot be read (its stored reference is unreadable)");
    const std::string problem =
        heap_.check_reference(base_ + reference->collection, reference->index, reference->length);
    if (!problem.empty()) fail(file_, label(name), problem + "; the file is damaged");
  }
  std::string label(const char* name) const {
    return (where_.empty() ? std::string("root") : where_) + " attribute " + name;
  }

  hid_t object_;
  std::string file_;
  std::string where_;
  std::uintmax_t file_bytes_;
  const data_detail::GlobalHeapIndex& heap_;
  std::uint64_t base_;
  std::size_t address_bytes_;
};

// How the file addresses its metadata, as HDF5 read it from the superblock.
data_detail::Hdf5Addressing read_addressing(hid_t file, const std::string& file_label,
                                            std::uintmax_t file_bytes) {
  const Hid create(H5Fget_create_plist(file));
  std::size_t address_bytes = 0, length_bytes = 0;
  hsize_t base = 0;
  if (!create || H5Pget_sizes(create.get(), &address_bytes, &length_bytes) < 0 ||
      H5Pget_userblock(create.get(), &base) < 0 || address_bytes < 2 || address_bytes > 8) {
    fail(file_label, "", "its superblock cannot be read (is the file damaged?)");
  }
  return {file_bytes, base, address_bytes, length_bytes};
}

RawMetadata read_root_attributes(hid_t file, const fs::path& path, const std::string& file_label,
                                 const fs::path& metadata_path,
                                 const data_detail::Hdf5Addressing& addressing) {
  // The string attributes h5py writes are variable-length, kept in the global heap: the heap
  // is walked, and each string's reference checked against it, before HDF5 reads one.
  const std::uintmax_t file_bytes = addressing.file_bytes;
  const std::uint64_t base = addressing.base;
  const std::size_t address_bytes = addressing.address_bytes;
  const std::size_t length_bytes = addressing.length_bytes;
  // Looking an attribute up decodes the root group's attribute messages, which HDF5 1.10.8
  // trusts as far as reading past them (as in an episode group; see EpisodeReader::read): the
  // header and whatever holds its attributes are checked from the file's bytes first.
  std::uint64_t root_header = 0;
  std::string problem = data_detail::find_root_object_header(path, addressing, root_header);
  if (problem.empty()) {
    problem = data_detail::check_attribute_storage(path, addressing, root_header,
                                                   "the root group's object header");
  }
  if (!problem.empty()) fail(file_label, "", problem);
  const data_detail::GlobalHeapIndex heap(path, file_bytes, length_bytes);
  if (!heap.problem().empty()) fail(file_label, "", heap.problem());
  AttributeReader attrs(file, file_label, "", file_bytes, heap, base, address_bytes);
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
// episode_10 before episode_2. Listing an old-style root group (a symbol table, as HDF5's
// default format writes it) walks its B-tree, symbol table nodes and local heap, which HDF5
// 1.10.8 trusts as far as reading through a null buffer (fuzz/regressions/fuzz_minari_reader/
// root-symbol-table-sibling-past-the-files-end.hdf5): the root group's header and what it
// leads to are checked from the file's bytes first.
std::vector<std::pair<std::int64_t, std::string>> list_episodes(
    hid_t file, const fs::path& path, const std::string& file_label,
    const data_detail::Hdf5Addressing& addressing) {
  const std::uintmax_t file_bytes = addressing.file_bytes;
  std::uint64_t root_header = 0;
  std::string problem = data_detail::find_root_object_header(path, addressing, root_header);
  if (problem.empty()) {
    problem =
        data_detail::check_group_symbol_table(path, addressing, root_header, "the root group");
  }
  if (!problem.empty()) fail(file_label, "", problem);
  H5G_info_t info;
  if (H5Gget_info(file, &info) < 0) fail(file_label, "", "its root group cannot be listed");
  std::vector<std::pair<std::int64_t, std::string>> episodes;
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    const ssize_t length =
        H5Lget_name_by_idx(file, ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
    if (length < 0) fail(file_label, "", "a root link name cannot be read");
    if (static_cast<std::uintmax_t>(length) > file_bytes) {
      fail(file_label, "", "a root link claims a name longer than the file (is it corrupt?)");
    }
    std::string name(static_cast<std::size_t>(length) + 1, '\0');
    if (H5Lget_name_by_idx(file, ".", H5_INDEX_NAME, H5_ITER_INC, i, name.data(), name.size(),
                           H5P_DEFAULT) != length) {
      fail(file_label, "", "a root link name cannot be read");
    }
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

// The file whose objects' headers are checked before HDF5 opens them.
struct HeaderCheck {
  fs::path path;
  data_detail::Hdf5Addressing addressing;
};

// Opens the object a link of `parent` names, refusing soft and external links: an external
// link names another file (which could be a FIFO or a device, or some other user's data) and
// a soft link another path of this one, so only hard links, the form h5py writes, are read.
// Opening a dataset decodes its dataspace, datatype, fill value, layout and filter messages,
// which HDF5 1.10.8 trusts as far as reading out of bounds (an enum larger than its base made
// it copy megabytes past a two-byte buffer; fuzz/regressions/fuzz_minari_reader/
// dataset-enum-larger-than-its-base.hdf5): given `check`, the object's header, found from the
// link alone, is parsed from the file's bytes first. An episode group is opened without it:
// opening a group decodes none of its messages' contents, and its attributes are not read.
Hid open_hard_link(hid_t parent, const std::string& name, const std::string& file_label,
                   const std::string& where, const HeaderCheck* check = nullptr) {
  H5L_info_t link{};
  if (H5Lget_info(parent, name.c_str(), &link, H5P_DEFAULT) < 0) {
    fail(file_label, where, "cannot be opened (its link is unreadable; is the file corrupt?)");
  }
  if (link.type != H5L_TYPE_HARD) {
    fail(file_label, where,
         std::string("is ") +
             (link.type == H5L_TYPE_SOFT       ? "a soft link"
              : link.type == H5L_TYPE_EXTERNAL ? "an external link to another file"
                                               : "a user-defined link") +
             "; gladius reads only groups and datasets stored in the file itself");
  }
  // A hard link's address is its object's header, from the base (the check refuses one past
  // the file's end).
  if (check != nullptr) {
    const std::string problem = data_detail::check_object_header(
        check->path, check->addressing, link.u.address, "its object header");
    if (!problem.empty()) fail(file_label, where, problem);
  }
  Hid object(H5Oopen(parent, name.c_str(), H5P_DEFAULT));
  if (!object) {
    fail(file_label, where,
         "cannot be opened (HDF5 cannot decode its header; is the file damaged?)");
  }
  return object;
}

// One dataset of an episode group, opened and described.
struct Field {
  Hid dataset;
  Hid type;
  std::vector<hsize_t> dims;
  std::uintmax_t elements = 0;  // product of dims
  std::string where;            // "episode_3/actions"
  H5T_class_t type_class = H5T_NO_CLASS;
  std::string dtype;
};

// What the datasets of one field may be, checked before their shapes and values.
enum class FieldKind { kObservations, kActions, kRewards, kFlags };

// Observations outside the Box bounds: counted over the whole file and reported once as a
// warning naming the first, since Minari itself does not enforce the bounds.
struct BoundsTally {
  std::uintmax_t outside = 0;
  std::string first;
};

class EpisodeReader {
 public:
  EpisodeReader(std::string file_label, HeaderCheck check, const data_detail::BoxSpace& box,
                int num_actions, std::uintmax_t file_bytes)
      : file_(std::move(file_label)),
        check_(std::move(check)),
        box_(box),
        obs_dim_(box.dim),
        num_actions_(num_actions),
        budget_(file_bytes) {}

  Episode read(hid_t file, const std::string& name) {
    Hid group = open_hard_link(file, name, file_, name);
    if (H5Iget_type(group.get()) != H5I_GROUP) {
      fail(file_, name, "is not a group; a Minari episode is a group of datasets");
    }
    Field obs = open(group.get(), name, "observations", FieldKind::kObservations);
    Field act = open(group.get(), name, "actions", FieldKind::kActions);
    Field rew = open(group.get(), name, "rewards", FieldKind::kRewards);
    Field term = open(group.get(), name, "terminations", FieldKind::kFlags);
    Field trunc = open(group.get(), name, "truncations", FieldKind::kFlags);

    const hsize_t steps = act.dims[0];
    if (obs.dims[0] - 1 != steps || obs.dims[0] == 0) {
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
    // An episode's attributes (total_steps, seed) are not read: the arrays already say how many
    // steps it has, and HDF5 1.10.8 finds an attribute by decoding every attribute message of
    // the group's header, where a corrupt one makes it copy from past the header it read (a
    // read far enough out of bounds to crash; fuzz/regressions/fuzz_minari_reader/
    // attribute-message-past-header.hdf5).

    Episode ep;
    ep.observations = read_observations(obs);
    ep.actions = read_actions(act);
    ep.rewards = read_rewards(rew);
    ep.terminations = read_flags(term);
    ep.truncations = read_flags(trunc);
    check_episode_end(name, term, trunc, ep);
    return ep;
  }

  const BoundsTally& bounds() const { return bounds_; }

 private:
  Field open(hid_t group, const std::string& episode, const char* name, FieldKind kind) {
    Field f;
    f.where = episode + "/" + name;
    if (H5Lexists(group, name, H5P_DEFAULT) <= 0) {
      fail(file_, f.where,
           "is missing; a Minari episode needs observations, actions, rewards, "
           "terminations and truncations");
    }
    f.dataset = open_hard_link(group, name, file_, f.where, &check_);
    if (H5Iget_type(f.dataset.get()) != H5I_DATASET) {
      fail(file_, f.where,
           "is a group, not an array (a Dict or Tuple space?); gladius reads a "
           "Box observation space and a Discrete action space");
    }
    f.type = Hid(H5Dget_type(f.dataset.get()));
    if (!f.type) fail(file_, f.where, "has an unreadable datatype (is the file corrupt?)");
    f.type_class = H5Tget_class(f.type.get());
    f.dtype = data_detail::hdf5_type_name(f.type.get());
    check_type(f, kind);

    Hid space(H5Dget_space(f.dataset.get()));
    if (!space) fail(file_, f.where, "has an unreadable shape (is the file corrupt?)");
    const int rank = H5Sget_simple_extent_ndims(space.get());
    if (rank < 0) fail(file_, f.where, "has an unreadable shape");
    f.dims.resize(static_cast<std::size_t>(rank));
    if (rank > 0 && H5Sget_simple_extent_dims(space.get(), f.dims.data(), nullptr) != rank) {
      fail(file_, f.where, "has an unreadable shape");
    }
    if (H5Sget_simple_extent_type(space.get()) != H5S_SIMPLE) f.dims.clear();
    check_shape(f, kind);

    // Every allocation below is this many elements (at most 8 bytes each in memory), so the
    // budget decides here, before anything is allocated, whether the file can hold them.
    std::uintmax_t bytes = H5Tget_size(f.type.get());
    f.elements = 1;
    for (hsize_t d : f.dims) {
      if (__builtin_mul_overflow(f.elements, d, &f.elements) ||
          __builtin_mul_overflow(bytes, d, &bytes)) {
        fail(file_, f.where,
             "has shape " + shape_string(f.dims) + ", more elements than any file can hold");
      }
    }
    const std::string refusal = budget_.admit(f.dataset.get(), bytes);
    if (!refusal.empty()) {
      fail(file_, f.where,
           "has shape " + shape_string(f.dims) + " (" + f.dtype + ") but " + refusal);
    }
    return f;
  }

  void check_type(const Field& f, FieldKind kind) const {
    switch (kind) {
      case FieldKind::kObservations:
        if (!data_detail::is_standard_float(f.type.get())) {
          fail(file_, f.where,
               "has dtype " + f.dtype +
                   "; gladius reads float32 or float64 "
                   "observations (a Box space)");
        }
        return;
      case FieldKind::kActions:
        if (!data_detail::is_standard_integer(f.type.get())) {
          fail(file_, f.where,
               "has dtype " + f.dtype +
                   "; Discrete actions must be integers "
                   "(Minari writes int64)");
        }
        return;
      case FieldKind::kRewards:
        if (!data_detail::is_standard_float(f.type.get()) &&
            !data_detail::is_standard_integer(f.type.get())) {
          fail(file_, f.where, "has dtype " + f.dtype + "; rewards must be numbers (float64)");
        }
        return;
      case FieldKind::kFlags:
        if (!data_detail::is_h5py_bool(f.type.get()) &&
            !data_detail::is_standard_integer(f.type.get())) {
          fail(file_, f.where,
               "has dtype " + f.dtype +
                   "; flags must be bool (h5py's "
                   "FALSE/TRUE enum) or 0/1 integers");
        }
        return;
    }
  }

  void check_shape(const Field& f, FieldKind kind) const {
    if (kind != FieldKind::kObservations) {
      if (f.dims.size() != 1) {
        fail(file_, f.where,
             "has shape " + shape_string(f.dims) +
                 ", expected (T,): one "
                 "entry per step");
      }
      return;
    }
    if (f.dims.size() != 2 || f.dims[1] != static_cast<hsize_t>(obs_dim_)) {
      fail(file_, f.where,
           "has shape " + shape_string(f.dims) +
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
    if (H5Tget_size(memory_type) != sizeof(T)) {
      throw std::logic_error("load_minari: memory type of " + f.where + " is not " +
                             std::to_string(sizeof(T)) + " bytes");
    }
    std::vector<T> values(static_cast<std::size_t>(f.elements));
    if (!values.empty() &&
        H5Dread(f.dataset.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0) {
      fail(file_, f.where, "cannot be read (" + f.dtype + " data; is the file truncated?)");
    }
    return values;
  }

  std::string cell(const Field& f, std::size_t i) const {
    const auto d = static_cast<std::size_t>(obs_dim_);
    return f.where + " row " + std::to_string(i / d) + " column " + std::to_string(i % d);
  }

  std::vector<float> read_observations(const Field& obs) {
    std::vector<float> values;
    if (H5Tget_size(obs.type.get()) == 4) {
      values = read_as<float>(obs, H5T_NATIVE_FLOAT);
      for (std::size_t i = 0; i < values.size(); ++i) {
        if (!std::isfinite(values[i])) {
          fail(file_, cell(obs, i),
               "value " + value_string(values[i]) + " is not finite; observations must be finite");
        }
      }
    } else {
      const std::vector<double> wide = read_as<double>(obs, H5T_NATIVE_DOUBLE);
      values.resize(wide.size());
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
    }
    tally_bounds(obs, values);
    return values;
  }

  void tally_bounds(const Field& obs, const std::vector<float>& values) {
    const auto d = static_cast<std::size_t>(obs_dim_);
    for (std::size_t i = 0; i < values.size(); ++i) {
      const double low = box_.low[i % d], high = box_.high[i % d];
      const double v = values[i];
      if (v >= low && v <= high) continue;
      if (bounds_.outside++ == 0) {
        bounds_.first = cell(obs, i) + ": value " + value_string(v) +
                        " is outside the observation space's bounds [" + value_string(low) + ", " +
                        value_string(high) + "]";
      }
    }
  }

  std::vector<std::int64_t> read_actions(const Field& act) const {
    const std::string n = std::to_string(num_actions_);
    auto refuse = [&](std::size_t row, const std::string& value) {
      fail(file_, act.where + " row " + std::to_string(row),
           "action " + value + " is outside [0, " + n + ") (the action space is Discrete(" + n +
               "))");
    };
    std::vector<std::int64_t> values;
    if (H5Tget_sign(act.type.get()) == H5T_SGN_NONE && H5Tget_size(act.type.get()) == 8) {
      // HDF5 would clip uint64 values above INT64_MAX to INT64_MAX: compare them unconverted.
      const std::vector<std::uint64_t> wide = read_as<std::uint64_t>(act, H5T_NATIVE_UINT64);
      for (std::size_t i = 0; i < wide.size(); ++i) {
        if (wide[i] >= static_cast<std::uint64_t>(num_actions_)) refuse(i, std::to_string(wide[i]));
        values.push_back(static_cast<std::int64_t>(wide[i]));
      }
      return values;
    }
    values = read_as<std::int64_t>(act, H5T_NATIVE_INT64);
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (values[i] < 0 || values[i] >= num_actions_) refuse(i, std::to_string(values[i]));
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
    auto refuse = [&](std::size_t row, const std::string& value) {
      fail(file_, flag.where + " row " + std::to_string(row),
           "value " + value + " is not a bool (0 or 1)");
    };
    std::vector<std::uint8_t> out;
    if (flag.type_class == H5T_ENUM) {
      // The enum was checked to be h5py's 1-byte FALSE = 0 / TRUE = 1, so reading it under its
      // own type copies the stored bytes without conversion: 0 and 1 are the members, anything
      // else is a byte no member names.
      out = read_as<std::uint8_t>(flag, flag.type.get());
      for (std::size_t i = 0; i < out.size(); ++i) {
        if (out[i] > 1) refuse(i, std::to_string(static_cast<std::int8_t>(out[i])));
      }
    } else if (H5Tget_sign(flag.type.get()) == H5T_SGN_NONE) {
      const std::vector<std::uint64_t> wide = read_as<std::uint64_t>(flag, H5T_NATIVE_UINT64);
      for (std::size_t i = 0; i < wide.size(); ++i) {
        if (wide[i] > 1) refuse(i, std::to_string(wide[i]));
        out.push_back(static_cast<std::uint8_t>(wide[i]));
      }
    } else {
      const std::vector<std::int64_t> wide = read_as<std::int64_t>(flag, H5T_NATIVE_INT64);
      for (std::size_t i = 0; i < wide.size(); ++i) {
        if (wide[i] != 0 && wide[i] != 1) refuse(i, std::to_string(wide[i]));
        out.push_back(static_cast<std::uint8_t>(wide[i]));
      }
    }
    return out;
  }

  // A Minari episode ends where the environment said done: terminated or truncated (both,
  // when a time limit falls on a terminal step) on its last step and on no step before it. A
  // flag inside an episode means episodes were concatenated; none at the end, that the
  // episode was cut short. Either would make the trainer bootstrap across episode bounds.
  void check_episode_end(const std::string& name, const Field& term, const Field& trunc,
                         const Episode& ep) const {
    const std::size_t steps = ep.actions.size();
    for (std::size_t t = 0; t + 1 < steps; ++t) {
      for (const auto& [field, flags] :
           {std::pair{&term, &ep.terminations}, std::pair{&trunc, &ep.truncations}}) {
        if ((*flags)[t] != 0) {
          fail(file_, field->where + " row " + std::to_string(t),
               "ends the episode " + std::to_string(steps - 1 - t) +
                   " step(s) before its last; an episode may end (terminations or "
                   "truncations 1) only on its last step, row " +
                   std::to_string(steps - 1));
        }
      }
    }
    if (steps > 0 && ep.terminations.back() == 0 && ep.truncations.back() == 0) {
      fail(file_, name,
           "its last step (row " + std::to_string(steps - 1) +
               ") is neither terminal nor truncated; every Minari episode ends with "
               "terminations or truncations 1 (was the episode cut short? set truncations 1 "
               "on its last step)");
    }
  }

  std::string file_;
  HeaderCheck check_;
  const data_detail::BoxSpace& box_;
  int obs_dim_;
  int num_actions_;
  StorageBudget budget_;
  BoundsTally bounds_;
};

Dataset load_minari_checked(const fs::path& path, MinariMetadata* metadata) {
  const Location where = locate(path);
  const std::string file_label = where.hdf5.string();
  // Refused by name before HDF5 sees it: HDF5 would block on a FIFO and call an unreadable
  // file "not an HDF5 file".
  const std::uintmax_t file_bytes = check_input_file(where.hdf5, "Minari dataset file");
  const Hdf5ErrorSilencer quiet;

  if (H5Fis_hdf5(where.hdf5.c_str()) <= 0) {
    fail(file_label, "", "is not an HDF5 file (a Minari dataset keeps its episodes in HDF5)");
  }
  Hid file(H5Fopen(where.hdf5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  if (!file) fail(file_label, "", "cannot be opened (is it truncated or still being written?)");

  const data_detail::Hdf5Addressing addressing =
      read_addressing(file.get(), file_label, file_bytes);
  std::error_code ec;
  const RawMetadata raw =
      fs::exists(where.metadata, ec)
          ? read_metadata_json(where.metadata)
          : read_root_attributes(file.get(), where.hdf5, file_label, where.metadata, addressing);
  const data_detail::BoxSpace box =
      data_detail::parse_box_space(raw.observation_space, raw.origin + ": observation_space");
  const int num_actions =
      data_detail::parse_discrete_space(raw.action_space, raw.origin + ": action_space");

  const auto names = list_episodes(file.get(), where.hdf5, file_label, addressing);
  if (names.empty()) {
    fail(file_label, "", "holds no episodes (no episode_<i> groups); there is nothing to train on");
  }
  if (raw.total_episodes && *raw.total_episodes != static_cast<std::int64_t>(names.size())) {
    fail(raw.origin, "total_episodes",
         "is " + std::to_string(*raw.total_episodes) + " but " + file_label + " holds " +
             std::to_string(names.size()) + " episodes; the dataset is incomplete or mixed up");
  }

  EpisodeReader reader(file_label, HeaderCheck{where.hdf5, addressing}, box, num_actions,
                       file_bytes);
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
    const BoundsTally& outside = reader.bounds();
    if (outside.outside > 0) {
      m.warnings.push_back(file_label + ": " + outside.first + " (" +
                           std::to_string(outside.outside) +
                           " observation value(s) lie outside the bounds; training uses them as "
                           "they are)");
    }
    *metadata = std::move(m);
  }
  return data;
}

}  // namespace

Dataset load_minari(const fs::path& path, MinariMetadata* metadata) {
  try {
    return load_minari_checked(path, metadata);
  } catch (const std::bad_alloc&) {
    // Sizes were checked against the file before allocating; what is left is a dataset that
    // is genuinely larger than this machine's memory.
    throw std::runtime_error(path.string() +
                             ": the dataset does not fit in memory (out of memory while "
                             "loading it)");
  } catch (const std::length_error&) {
    throw std::runtime_error(path.string() + ": the dataset does not fit in memory");
  }
}

}  // namespace gladius
