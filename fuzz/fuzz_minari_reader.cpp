// libFuzzer target: load_minari on arbitrary bytes as main_data.hdf5, twice per input:
// beside a valid Minari 0.5 metadata.json (CartPole's spaces, as the fixtures in tests/data
// have), so that the episodes are what varies, and alone, so that the Minari 0.4 root
// attributes are read from the file too. An exception is a refusal, as intended; a crash, a
// sanitizer report, a leak, a hang or a dataset larger than the file can back is a bug.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <string>

#include "fuzz/fuzz_input_file.hpp"
#include "gladius/dataset.hpp"

namespace {

constexpr const char* kCartPoleMetadata =
    R"({"total_episodes": null, "total_steps": null, "data_format": "hdf5", )"
    R"("observation_space": "{\"type\": \"Box\", \"dtype\": \"float32\", \"shape\": [4], )"
    R"(\"low\": [-4.8, -Infinity, -0.42, -Infinity], \"high\": [4.8, Infinity, 0.42, )"
    R"(Infinity]}", "action_space": "{\"type\": \"Discrete\", \"dtype\": \"int64\", )"
    R"(\"start\": 0, \"n\": 2}", "env_spec": null, "dataset_id": "fuzz/cartpole-v0"})";

// What the loaded transitions may occupy: the reader admits only data the file stores (at most
// gzip's 1032-fold expansion of its bytes), widened at most 8-fold in memory (int8 flags and
// actions read as wider integers, observations duplicated as next observations).
std::size_t memory_bound(std::size_t file_bytes) {
  return 16 * 1032 * file_bytes + (std::size_t{1} << 20);
}

void load(const std::filesystem::path& file, std::size_t file_bytes) {
  try {
    gladius::MinariMetadata meta;
    const gladius::Dataset d = gladius::load_minari(file, &meta);
    const std::size_t bytes = (d.obs.size() + d.next_obs.size() + d.reward.size()) * sizeof(float) +
                              d.action.size() * sizeof(std::int32_t) + d.terminated.size() +
                              d.truncated.size();
    if (bytes > memory_bound(file_bytes)) {
      std::fprintf(stderr, "load_minari kept %zu bytes from a %zu-byte file\n", bytes, file_bytes);
      std::abort();
    }
  } catch (const std::exception&) {
    // refused with a message: the outcome wanted for a bad file
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using gladius::fuzz::write_input;
  static const bool metadata_written = [] {
    const std::string text = kCartPoleMetadata;
    write_input("v05/data/metadata.json", reinterpret_cast<const std::uint8_t*>(text.data()),
                text.size());
    return true;
  }();
  (void)metadata_written;
  load(write_input("v05/data/main_data.hdf5", data, size), size);
  load(write_input("v04/data/main_data.hdf5", data, size), size);
  return 0;
}
