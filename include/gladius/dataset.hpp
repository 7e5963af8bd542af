// Offline datasets: flat transitions (structure of arrays) and the Minari on-disk layout.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace gladius {

// n transitions (s, a, r, s', terminated, truncated), row-major observations.
struct Dataset {
  int obs_dim = 0;
  int num_actions = 0;
  std::vector<float> obs;       // n x obs_dim
  std::vector<float> next_obs;  // n x obs_dim
  std::vector<std::int32_t> action;
  std::vector<float> reward;
  std::vector<std::uint8_t> terminated;
  std::vector<std::uint8_t> truncated;

  std::int64_t size() const { return static_cast<std::int64_t>(action.size()); }
  // Throws std::invalid_argument naming the field and row on inconsistent sizes, non-finite
  // values, actions outside [0, num_actions), flags other than 0/1, or no transitions at all.
  // `origin` (a file name, "training dataset") starts the message.
  void validate(const std::string& origin) const;
};

// One episode as Minari stores it: T actions and T + 1 observations.
struct Episode {
  std::vector<float> observations;  // (T + 1) x obs_dim
  std::vector<std::int64_t> actions;
  std::vector<double> rewards;
  std::vector<std::uint8_t> terminations;
  std::vector<std::uint8_t> truncations;
  // The seed the episode was reset with, written as the episode's `seed` attribute as Minari
  // does; none when unknown.
  std::optional<std::uint64_t> seed;
  std::int64_t length() const { return static_cast<std::int64_t>(actions.size()); }
};

// Dataset-level facts written to / read from metadata.json. save_minari needs obs_dim and
// num_actions and counts total_episodes / total_steps itself; load_minari fills every field.
struct MinariMetadata {
  std::string dataset_id = "gladius/dataset-v0";
  std::string env_id;  // "" when unknown
  int obs_dim = 0;
  int num_actions = 0;
  std::int64_t total_episodes = 0;
  std::int64_t total_steps = 0;
  double mean_episode_return = 0;  // informational; computed from the episodes on save and load
  // Per-dimension bounds of the Box observation space (obs_dim entries, +-infinity where
  // unbounded). Empty when writing means unbounded, as for CartPole's velocities.
  std::vector<double> obs_low;
  std::vector<double> obs_high;
  // What `minari show` displays; empty fields are left out of metadata.json, as Minari leaves
  // out what it was not given.
  std::string algorithm_name;
  std::vector<std::string> author;
  std::vector<std::string> author_email;
  std::string code_permalink;
  std::string description;
  // What load_minari noticed but did not refuse, one sentence each naming the file (e.g.
  // observations outside obs_low/obs_high, which Minari does not enforce). Not written.
  std::vector<std::string> warnings;
};

// Reads a Minari dataset. `path` is the dataset folder, its data/ folder, or main_data.hdf5
// itself. Supports Minari 0.5 (data/metadata.json beside main_data.hdf5) and 0.4 (metadata in
// the HDF5 root attributes). Validates everything before using it (datatypes, shapes against
// the bytes the file stores, values, episode ends); throws std::runtime_error naming file,
// episode, field and row on any defect, and never allocates more than the file can back.
Dataset load_minari(const std::filesystem::path& path, MinariMetadata* metadata = nullptr);

// Writes episodes in the Minari 0.5 layout under `dataset_dir` (data/main_data.hdf5 and
// metadata.json, as minari.create_dataset_from_buffers writes them: an `infos` group and the
// `id`, `total_steps` and, when known, `seed` attributes per episode; metadata.json with
// Minari's keys in Minari's order), each file through a temporary and a rename.
void save_minari(const std::filesystem::path& dataset_dir, const std::vector<Episode>& episodes,
                 const MinariMetadata& metadata);

// Where Minari keeps its local datasets: $MINARI_DATASETS_PATH when set (and not empty), else
// ~/.minari/datasets, as minari.storage.get_dataset_path resolves it. Throws
// std::runtime_error when neither MINARI_DATASETS_PATH nor HOME is set.
std::filesystem::path minari_datasets_path();

// Throws std::invalid_argument unless `id` is a dataset id Minari accepts:
// [namespace/...]name-v<version>, each part of letters, digits, '_' and '-'.
void check_minari_dataset_id(const std::string& id);

// What a command's --dataset names: an existing path is itself (a dataset folder, its data/
// folder or main_data.hdf5); anything else is read as a Minari dataset id and resolved under
// minari_datasets_path(), as minari.load_dataset(id) does. Throws std::runtime_error naming both
// places looked in when neither holds a dataset.
std::filesystem::path resolve_minari_dataset(const std::string& path_or_id);

// Writes the namespace_metadata.json files Minari keeps in each namespace folder of `id` under
// `root` (an empty JSON object where there is none), so minari's namespace listing knows them.
void write_minari_namespaces(const std::filesystem::path& root, const std::string& id);

// Flattens episodes into transitions (s_t, a_t, r_t, s_{t+1}, term_t, trunc_t), in episode
// order. Throws std::invalid_argument naming the episode and field when an episode's arrays
// disagree in length, or when the result fails Dataset::validate.
Dataset flatten_episodes(const std::vector<Episode>& episodes, int obs_dim, int num_actions);

}  // namespace gladius
