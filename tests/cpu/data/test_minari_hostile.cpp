// load_minari on files crafted to mislead it, each written here with the HDF5 C API: datatypes
// whose description HDF5 would trust (an enum over a 4-bit base, a 2-byte float), shapes the
// stored bytes cannot back (a sparse 1e8-row dataset in a few KB), data outside the file
// (external storage, soft and external links), attributes with more than one value, broken
// episode ends, and inputs that are not regular files. Each must be refused with a message
// naming the file, the dataset path in it and what was expected; nothing may be allocated for
// what the file does not hold.
#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/dataset.hpp"
#include "tests/cpu/data/hdf5_test_id.hpp"

namespace gladius {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;

const fs::path kFixtures = fs::path(GLADIUS_TEST_DATA_DIR) / "minari";

// CartPole's spaces, as the fixtures have them: obs_dim 4, Discrete(2), |x| <= 4.8.
constexpr const char* kMetadata =
    R"({"total_episodes": 2, "total_steps": 5, "data_format": "hdf5", )"
    R"("observation_space": "{\"type\": \"Box\", \"dtype\": \"float32\", \"shape\": [4], )"
    R"(\"low\": [-4.8, -Infinity, -0.42, -Infinity], \"high\": [4.8, Infinity, 0.42, )"
    R"(Infinity]}", "action_space": "{\"type\": \"Discrete\", \"dtype\": \"int64\", )"
    R"(\"start\": 0, \"n\": 2}", "env_spec": null, "dataset_id": "gladius/hostile-v0"})";

// Every scratch folder of this process, removed when the test program ends.
fs::path scratch_root() {
  return fs::temp_directory_path() / ("gladius-hostile-" + std::to_string(::getpid()));
}
class RemoveScratch : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(scratch_root(), ec);
  }
};
const auto* const kRemoveScratch = ::testing::AddGlobalTestEnvironment(new RemoveScratch);

fs::path scratch(const std::string& name) {
  const fs::path dir = scratch_root() / name;
  fs::remove_all(dir);
  fs::create_directories(dir / "data");
  return dir;
}

using Id = test::Hdf5Id;

void write(hid_t group, const char* name, hid_t file_type, hid_t memory_type,
           std::vector<hsize_t> dims, const void* data, hid_t create = H5P_DEFAULT) {
  const Id space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr));
  const Id dataset(H5Dcreate2(group, name, file_type, space, H5P_DEFAULT, create, H5P_DEFAULT));
  if (data != nullptr) {
    if (H5Dwrite(dataset, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0) {
      throw std::runtime_error(std::string("cannot write ") + name);
    }
  }
}

hid_t bool_type() {
  const hid_t type = H5Tenum_create(H5T_STD_I8LE);
  const std::int8_t no = 0, yes = 1;
  H5Tenum_insert(type, "FALSE", &no);
  H5Tenum_insert(type, "TRUE", &yes);
  return type;
}

// One valid episode of T steps in `group`: obs rows t = (t, 0, 0, 0) / 8, actions t % 2,
// rewards 1, terminated on the last step. `skip` names a dataset the caller writes itself.
void write_episode(hid_t file, const char* name, int steps, const std::string& skip = "") {
  const Id group(H5Gcreate2(file, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  const auto t = static_cast<hsize_t>(steps);
  std::vector<float> obs(4 * (t + 1), 0.0f);
  for (hsize_t i = 0; i <= t; ++i) obs[4 * i] = static_cast<float>(i) / 8;
  std::vector<std::int64_t> actions(t);
  for (hsize_t i = 0; i < t; ++i) actions[i] = static_cast<std::int64_t>(i % 2);
  const std::vector<double> rewards(t, 1.0);
  std::vector<std::int8_t> term(t, 0), trunc(t, 0);
  if (t > 0) term[t - 1] = 1;
  const Id flag(bool_type());
  if (skip != "observations") {
    write(group, "observations", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {t + 1, 4}, obs.data());
  }
  if (skip != "actions") {
    write(group, "actions", H5T_STD_I64LE, H5T_NATIVE_INT64, {t}, actions.data());
  }
  if (skip != "rewards") {
    write(group, "rewards", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {t}, rewards.data());
  }
  if (skip != "terminations") write(group, "terminations", flag, flag, {t}, term.data());
  if (skip != "truncations") write(group, "truncations", flag, flag, {t}, trunc.data());
}

// A dataset folder: metadata.json (2 episodes, 5 steps) and main_data.hdf5 with episode_0
// (2 steps) and episode_1 (3 steps); `customise` then changes the file.
fs::path dataset(const std::string& name,
                 const std::function<void(hid_t file)>& customise = nullptr,
                 const std::string& skip_in_episode_1 = "") {
  const fs::path dir = scratch(name);
  std::ofstream(dir / "data" / "metadata.json") << kMetadata;
  const Id file(H5Fcreate((dir / "data" / "main_data.hdf5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT,
                          H5P_DEFAULT));
  write_episode(file, "episode_0", 2);
  write_episode(file, "episode_1", 3, skip_in_episode_1);
  if (customise) customise(file);
  return dir;
}

std::string load_error(const fs::path& dir) {
  try {
    load_minari(dir);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "(loaded without error)";
}

hid_t group_of(hid_t file, const char* name) {
  return H5Gopen2(file, name, H5P_DEFAULT);
}

TEST(LoadMinariHostile, TheBaselineFileLoads) {
  // Every case below changes one thing of this file.
  const Dataset d = load_minari(dataset("baseline"));
  EXPECT_EQ(d.size(), 5);
  EXPECT_EQ(d.terminated, (std::vector<std::uint8_t>{0, 1, 0, 0, 1}));
}

TEST(LoadMinariHostile, RefusesAnEnumOverANonStandardBase) {
  // An enum of size 1 whose base is a 4-bit integer: HDF5's native conversion of such a type
  // writes at sizes the file invents, so it is refused before any member is read.
  const fs::path dir = dataset(
      "enum-base",
      [](hid_t file) {
        const Id group(group_of(file, "episode_1"));
        const Id base(H5Tcopy(H5T_STD_I8LE));
        H5Tset_precision(base, 4);
        const Id type(H5Tenum_create(base));
        const std::int8_t no = 0, yes = 1;
        H5Tenum_insert(type, "FALSE", &no);
        H5Tenum_insert(type, "TRUE", &yes);
        const std::vector<std::int8_t> flags = {0, 0, 1};
        write(group, "terminations", type, type, {3}, flags.data());
      },
      "terminations");
  EXPECT_THAT(load_error(dir),
              AllOf(HasSubstr("main_data.hdf5"), HasSubstr("episode_1/terminations"),
                    HasSubstr("dtype enum"), HasSubstr("flags must be bool")));
}

TEST(LoadMinariHostile, RefusesEnumsThatAreNotH5pyBool) {
  struct Case {
    const char* name;
    std::vector<std::pair<const char*, std::int8_t>> members;
  };
  for (const Case& c :
       {Case{"three", {{"FALSE", 0}, {"TRUE", 1}, {"MAYBE", 2}}},
        Case{"swapped", {{"FALSE", 1}, {"TRUE", 0}}}, Case{"renamed", {{"NO", 0}, {"YES", 1}}}}) {
    const fs::path dir = dataset(
        std::string("enum-") + c.name,
        [&](hid_t file) {
          const Id group(group_of(file, "episode_1"));
          const Id type(H5Tenum_create(H5T_STD_I8LE));
          for (const auto& [member, value] : c.members) H5Tenum_insert(type, member, &value);
          const std::vector<std::int8_t> flags = {0, 0, 0};
          write(group, "truncations", type, type, {3}, flags.data());
        },
        "truncations");
    EXPECT_THAT(load_error(dir), AllOf(HasSubstr("episode_1/truncations"), HasSubstr("enum")))
        << c.name;
  }
}

TEST(LoadMinariHostile, RefusesFloatsThatAreNotIeee) {
  const fs::path dir = dataset(
      "half-float",
      [](hid_t file) {
        const Id group(group_of(file, "episode_1"));
        const Id half(H5Tcopy(H5T_IEEE_F32LE));  // IEEE binary16's fields
        H5Tset_fields(half, 15, 10, 5, 0, 10);
        H5Tset_size(half, 2);
        H5Tset_ebias(half, 15);
        const std::vector<float> obs(16, 0.5f);
        write(group, "observations", half, H5T_NATIVE_FLOAT, {4, 4}, obs.data());
      },
      "observations");
  EXPECT_THAT(load_error(dir),
              AllOf(HasSubstr("episode_1/observations"), HasSubstr("non-IEEE 2-byte float"),
                    HasSubstr("float32 or float64")));
}

TEST(LoadMinariHostile, ReadsBigEndianStandardTypes) {
  // The exact-type check accepts numpy's '>f4', '>i8' and '>f8' like their little-endian forms.
  const fs::path fresh = scratch("big-endian");
  std::ofstream(fresh / "data" / "metadata.json") << kMetadata;
  {
    const Id file(H5Fcreate((fresh / "data" / "main_data.hdf5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT,
                            H5P_DEFAULT));
    write_episode(file, "episode_0", 2);
    const Id group(H5Gcreate2(file, "episode_1", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    std::vector<float> obs(16, 0.0f);
    for (int t = 0; t < 4; ++t)
      obs[static_cast<std::size_t>(4 * t)] = 0.25f * static_cast<float>(t);
    const std::vector<std::int64_t> actions = {1, 0, 1};
    const std::vector<double> rewards = {0.5, 0.5, 0.5};
    const std::vector<std::int8_t> term = {0, 0, 0}, trunc = {0, 0, 1};
    const Id flag(bool_type());
    write(group, "observations", H5T_IEEE_F32BE, H5T_NATIVE_FLOAT, {4, 4}, obs.data());
    write(group, "actions", H5T_STD_I64BE, H5T_NATIVE_INT64, {3}, actions.data());
    write(group, "rewards", H5T_IEEE_F64BE, H5T_NATIVE_DOUBLE, {3}, rewards.data());
    write(group, "terminations", flag, flag, {3}, term.data());
    write(group, "truncations", H5T_STD_U8BE, H5T_NATIVE_INT8, {3}, trunc.data());
  }
  const Dataset d = load_minari(fresh);
  ASSERT_EQ(d.size(), 5);
  EXPECT_EQ(d.action[3], 0);
  EXPECT_EQ(d.reward[4], 0.5f);
  EXPECT_EQ(d.next_obs[4 * 4], 0.75f);
  EXPECT_EQ(d.truncated[4], 1);
}

TEST(LoadMinariHostile, RefusesASparseDatasetLargerThanTheFile) {
  // 1e8 declared steps backed by no allocated chunk: HDF5 would return fill values, and a
  // reader believing the shape would allocate 800 MB for actions alone.
  const fs::path dir = dataset(
      "sparse",
      [](hid_t file) {
        const Id group(group_of(file, "episode_1"));
        const Id create(H5Pcreate(H5P_DATASET_CREATE));
        const hsize_t chunk = 1024;
        H5Pset_chunk(create, 1, &chunk);
        write(group, "actions", H5T_STD_I64LE, H5T_NATIVE_INT64, {100000000}, nullptr, create);
      },
      "actions");
  EXPECT_LT(fs::file_size(dir / "data" / "main_data.hdf5"), 64u * 1024);
  EXPECT_THAT(load_error(dir),
              AllOf(HasSubstr("episode_1/actions"), HasSubstr("shape (100000000,)"),
                    HasSubstr("declares 800000000 bytes of data but the file stores 0 bytes")));
}

TEST(LoadMinariHostile, ReadsGzipAndRefusesOtherFilters) {
  const fs::path gzip = dataset(
      "gzip",
      [](hid_t file) {
        const Id group(group_of(file, "episode_1"));
        const Id create(H5Pcreate(H5P_DATASET_CREATE));
        const hsize_t chunk = 2;
        H5Pset_chunk(create, 1, &chunk);
        H5Pset_shuffle(create);
        H5Pset_deflate(create, 6);
        const std::vector<double> rewards = {2.0, 2.0, 2.0};
        write(group, "rewards", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {3}, rewards.data(), create);
      },
      "rewards");
  const Dataset d = load_minari(gzip);
  EXPECT_EQ(d.reward, (std::vector<float>{1, 1, 2, 2, 2}));

  const fs::path nbit = dataset(
      "nbit",
      [](hid_t file) {
        const Id group(group_of(file, "episode_1"));
        const Id create(H5Pcreate(H5P_DATASET_CREATE));
        const hsize_t chunk = 3;
        H5Pset_chunk(create, 1, &chunk);
        H5Pset_nbit(create);
        const std::vector<std::int64_t> actions = {0, 1, 0};
        write(group, "actions", H5T_STD_I64LE, H5T_NATIVE_INT64, {3}, actions.data(), create);
      },
      "actions");
  EXPECT_THAT(load_error(nbit), AllOf(HasSubstr("episode_1/actions"), HasSubstr("nbit"),
                                      HasSubstr("stored plain or with gzip")));
}

TEST(LoadMinariHostile, RefusesDataStoredOutsideTheFile) {
  // External raw storage names another file, which could be a FIFO or some other user's data.
  const fs::path raw = scratch("external-raw") / "raw-rewards.bin";  // an absolute name
  const fs::path external = dataset(
      "external",
      [&raw](hid_t file) {
        const Id group(group_of(file, "episode_1"));
        const Id create(H5Pcreate(H5P_DATASET_CREATE));
        H5Pset_external(create, raw.c_str(), 0, 3 * sizeof(double));
        const std::vector<double> rewards = {1.0, 1.0, 1.0};
        write(group, "rewards", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {3}, rewards.data(), create);
      },
      "rewards");
  EXPECT_THAT(load_error(external),
              AllOf(HasSubstr("episode_1/rewards"), HasSubstr("external files")));

  const fs::path soft = scratch("soft-link");
  std::ofstream(soft / "data" / "metadata.json") << kMetadata;
  {
    const Id file(H5Fcreate((soft / "data" / "main_data.hdf5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT,
                            H5P_DEFAULT));
    write_episode(file, "episode_0", 2);
    write_episode(file, "steps", 3);
    H5Lcreate_soft("/steps", file, "episode_1", H5P_DEFAULT, H5P_DEFAULT);
  }
  EXPECT_THAT(load_error(soft), AllOf(HasSubstr("episode_1"), HasSubstr("is a soft link")));

  const fs::path linked = scratch("external-link");
  std::ofstream(linked / "data" / "metadata.json") << kMetadata;
  {
    const Id file(H5Fcreate((linked / "data" / "main_data.hdf5").c_str(), H5F_ACC_TRUNC,
                            H5P_DEFAULT, H5P_DEFAULT));
    write_episode(file, "episode_0", 2);
    H5Lcreate_external("/dev/stdin", "/episode_0", file, "episode_1", H5P_DEFAULT, H5P_DEFAULT);
  }
  EXPECT_THAT(load_error(linked),
              AllOf(HasSubstr("episode_1"), HasSubstr("external link to another file")));
}

TEST(LoadMinariHostile, RefusesAttributesHoldingSeveralValues) {
  const fs::path steps = dataset("steps-attribute", [](hid_t file) {
    const Id group(group_of(file, "episode_1"));
    const hsize_t two = 2;
    const Id space(H5Screate_simple(1, &two, nullptr));
    const Id attr(H5Acreate2(group, "total_steps", H5T_STD_I64LE, space, H5P_DEFAULT, H5P_DEFAULT));
    const std::int64_t values[2] = {3, 3};
    H5Awrite(attr, H5T_NATIVE_INT64, values);
  });
  // An episode's attributes are never read (the arrays give its length; HDF5 1.10.8 reads out
  // of bounds looking one up in a corrupt header), so a malformed one changes nothing.
  EXPECT_EQ(load_minari(steps).size(), load_minari(dataset("baseline")).size());

  // Minari 0.4 keeps the spaces in root attributes: three strings where one is read would
  // overrun a one-string buffer.
  const fs::path spaces = dataset("spaces-attribute", [](hid_t file) {
    const hsize_t three = 3;
    const Id space(H5Screate_simple(1, &three, nullptr));
    const Id type(H5Tcopy(H5T_C_S1));
    H5Tset_size(type, 8);
    const char text[3][8] = {"{}", "{}", "{}"};
    for (const char* name : {"observation_space", "action_space"}) {
      const Id attr(H5Acreate2(file, name, type, space, H5P_DEFAULT, H5P_DEFAULT));
      H5Awrite(attr, type, text);
    }
  });
  fs::remove(spaces / "data" / "metadata.json");
  EXPECT_THAT(load_error(spaces), AllOf(HasSubstr("root attribute observation_space"),
                                        HasSubstr("holds 3 values, expected one string")));
}

TEST(LoadMinariHostile, EpisodesEndOnTheirLastStepAndOnlyThere) {
  // A copy of the baseline whose episode_1 (3 steps) has the given flags.
  auto flags_dataset = [&](const std::string& name, std::vector<std::int8_t> term,
                           std::vector<std::int8_t> trunc) {
    const fs::path dir = scratch(name);
    std::ofstream(dir / "data" / "metadata.json") << kMetadata;
    const Id file(H5Fcreate((dir / "data" / "main_data.hdf5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT,
                            H5P_DEFAULT));
    write_episode(file, "episode_0", 2);
    const Id group(H5Gcreate2(file, "episode_1", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    std::vector<float> obs(16, 0.0f);
    const std::vector<std::int64_t> actions = {0, 1, 0};
    const std::vector<double> rewards = {1.0, 1.0, 1.0};
    const Id flag(bool_type());
    write(group, "observations", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {4, 4}, obs.data());
    write(group, "actions", H5T_STD_I64LE, H5T_NATIVE_INT64, {3}, actions.data());
    write(group, "rewards", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {3}, rewards.data());
    write(group, "terminations", flag, flag, {3}, term.data());
    write(group, "truncations", flag, flag, {3}, trunc.data());
    return dir;
  };
  EXPECT_THAT(load_error(flags_dataset("flag-mid", {0, 1, 1}, {0, 0, 0})),
              AllOf(HasSubstr("episode_1/terminations row 1"),
                    HasSubstr("ends the episode 1 step(s) before its last"),
                    HasSubstr("only on its last step, row 2")));
  EXPECT_THAT(load_error(flags_dataset("trunc-mid", {0, 0, 1}, {1, 0, 0})),
              HasSubstr("episode_1/truncations row 0"));
  EXPECT_THAT(load_error(flags_dataset("no-end", {0, 0, 0}, {0, 0, 0})),
              AllOf(HasSubstr("episode_1: its last step (row 2) is neither terminal nor truncated"),
                    HasSubstr("set truncations 1")));
  // A time limit falling on a terminal step sets both: that is an ordinary end.
  const Dataset both = load_minari(flags_dataset("both", {0, 0, 1}, {0, 0, 1}));
  EXPECT_EQ(both.terminated[4], 1);
  EXPECT_EQ(both.truncated[4], 1);
}

TEST(LoadMinariHostile, ObservationsOutsideTheBoxAreAWarning) {
  const fs::path dir = dataset(
      "out-of-bounds",
      [](hid_t file) {
        const Id group(group_of(file, "episode_1"));
        std::vector<float> obs(16, 0.0f);
        obs[2 * 4 + 0] = 7.5f;   // row 2 column 0: above x's bound 4.8
        obs[3 * 4 + 2] = -1.0f;  // row 3 column 2: below the angle's -0.42
        write(group, "observations", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {4, 4}, obs.data());
      },
      "observations");
  MinariMetadata meta;
  const Dataset d = load_minari(dir, &meta);
  EXPECT_EQ(d.size(), 5);
  ASSERT_EQ(meta.warnings.size(), 1u);
  EXPECT_THAT(meta.warnings[0],
              AllOf(HasSubstr("main_data.hdf5: episode_1/observations row 2 column 0"),
                    HasSubstr("value 7.5 is outside the observation space's bounds [-4.8, 4.8]"),
                    HasSubstr("2 observation value(s)")));
  // The real minari fixture stays inside its bounds: no warning.
  MinariMetadata clean;
  load_minari(kFixtures / "cartpole-tiny-v0", &clean);
  EXPECT_TRUE(clean.warnings.empty());
}

TEST(LoadMinariHostile, RefusesNonRegularFilesByName) {
  const fs::path fifo = scratch("fifo");
  std::ofstream(fifo / "data" / "metadata.json") << kMetadata;
  ASSERT_EQ(::mkfifo((fifo / "data" / "main_data.hdf5").c_str(), 0600), 0);
  // Without the check the open would block here forever (no writer).
  EXPECT_THAT(load_error(fifo), AllOf(HasSubstr("data/main_data.hdf5"),
                                      HasSubstr("is a FIFO (named pipe), not a regular file")));

  const fs::path meta_fifo = dataset("metadata-fifo");
  fs::remove(meta_fifo / "data" / "metadata.json");
  ASSERT_EQ(::mkfifo((meta_fifo / "data" / "metadata.json").c_str(), 0600), 0);
  EXPECT_THAT(load_error(meta_fifo),
              AllOf(HasSubstr("data/metadata.json"), HasSubstr("is a FIFO (named pipe)")));

  const fs::path folder = scratch("folder");
  fs::create_directories(folder / "data" / "main_data.hdf5");
  EXPECT_THAT(load_error(folder), AllOf(HasSubstr("data/main_data.hdf5: is a directory"),
                                        HasSubstr("not a regular file")));

  EXPECT_THAT(load_error("/dev/zero"), HasSubstr("/dev/zero: is a character device"));
}

// The Minari 0.4 fixture with the first object of its global heap collection patched: the
// collection holds the variable-length strings of the root attributes (the spaces).
fs::path patched_heap(const std::string& name, std::uint16_t index, std::uint64_t size,
                      std::size_t& heap) {
  const fs::path dir = scratch(name);
  const fs::path file = dir / "data" / "main_data.hdf5";
  fs::copy_file(kFixtures / "minari04-acrobot-tiny" / "data" / "main_data.hdf5", file);
  std::string bytes;
  {
    std::ifstream in(file, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  heap = bytes.find("GCOL");
  if (heap == std::string::npos) throw std::runtime_error("the fixture has no global heap");
  const std::size_t object = heap + 16;  // after the collection's 16-byte header
  std::memcpy(bytes.data() + object, &index, sizeof(index));  // both little-endian
  std::memcpy(bytes.data() + object + 8, &size, sizeof(size));
  std::ofstream(file, std::ios::binary | std::ios::trunc) << bytes;
  return dir;
}

TEST(LoadMinariHostile, RefusesGlobalHeapObjectsHdf5WouldMisread) {
  // Found by fuzz_minari_reader: index 0 and size 0 make HDF5 1.10's walk of the collection
  // stop advancing (a hang inside H5Aread); a size past the collection's end made H5Aread copy
  // petabytes (a crash); so did a collection smaller than the format allows.
  std::size_t heap = 0;
  const std::string endless = load_error(patched_heap("endless-heap", 0, 0, heap));
  EXPECT_THAT(endless, AllOf(HasSubstr("main_data.hdf5"),
                             HasSubstr("global heap collection at byte " + std::to_string(heap)),
                             HasSubstr("HDF5 1.10 would read forever")));
  EXPECT_THAT(load_error(patched_heap("long-heap-object", 1, std::uint64_t{1} << 49, heap)),
              AllOf(HasSubstr("holds an object (index 1, size 562949953421312)"),
                    HasSubstr("reaches past the collection's end")));
  // A collection claiming only its header's 16 bytes made H5Aread copy an object it never
  // decoded (a crash).
  const fs::path small = scratch("small-heap");
  fs::copy_file(kFixtures / "minari04-acrobot-tiny" / "data" / "main_data.hdf5",
                small / "data" / "main_data.hdf5");
  {
    std::fstream file(small / "data" / "main_data.hdf5",
                      std::ios::in | std::ios::out | std::ios::binary);
    const std::uint64_t sixteen = 16;
    file.seekp(static_cast<std::streamoff>(heap + 8));  // the collection's size
    file.write(reinterpret_cast<const char*>(&sixteen), sizeof(sixteen));
  }
  EXPECT_THAT(load_error(small), HasSubstr("claims 16 bytes, less than the format's 4096"));
  // The fixture itself passes the same checks.
  EXPECT_NO_THROW(load_minari(kFixtures / "minari04-acrobot-tiny"));
}

TEST(LoadMinariHostile, RefusesAStringLongerThanItsStoredReference) {
  // A Minari 0.4 root attribute as HDF5 writes it by default (a variable-length string whose
  // bytes are a global heap object), with the length its reference records cut to 2: HDF5
  // 1.10 would size its buffer by that length and copy the heap object's whole 112 bytes.
  const fs::path dir = scratch("short-reference");
  const fs::path file = dir / "data" / "main_data.hdf5";
  const std::string space(112, 'x');
  {
    const Id f(H5Fcreate(file.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
    const Id type(H5Tcopy(H5T_C_S1));
    H5Tset_size(type, H5T_VARIABLE);
    const Id scalar(H5Screate(H5S_SCALAR));
    const Id attr(H5Acreate2(f, "observation_space", type, scalar, H5P_DEFAULT, H5P_DEFAULT));
    const char* text = space.c_str();
    H5Awrite(attr, type, &text);
  }
  std::string bytes;
  {
    std::ifstream in(file, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  // The stored reference: length 112 (4 bytes), the collection's address (8), index 1 (4).
  const std::uint64_t heap = bytes.find("GCOL");
  ASSERT_NE(heap, std::string::npos);
  std::string reference(16, '\0');
  const std::uint32_t length = 112, index = 1;
  std::memcpy(reference.data(), &length, 4);
  std::memcpy(reference.data() + 4, &heap, 8);
  std::memcpy(reference.data() + 12, &index, 4);
  const std::size_t at = bytes.find(reference);
  ASSERT_NE(at, std::string::npos) << "no stored reference to patch";
  bytes[at] = 2;
  std::ofstream(file, std::ios::binary | std::ios::trunc) << bytes;
  EXPECT_THAT(load_error(dir),
              AllOf(HasSubstr("main_data.hdf5: root attribute observation_space"),
                    HasSubstr("records 2 bytes but its global heap object holds 112")));
}

// load_minari in a child process that runs as `nobody` when this test runs as root (root reads
// any file whatever its mode); returns the child's message.
std::string load_error_unprivileged(const fs::path& dir) {
  int pipe_fds[2];
  if (::pipe(pipe_fds) != 0) return "(pipe failed)";
  const pid_t child = ::fork();
  if (child == 0) {
    ::close(pipe_fds[0]);
    if (::geteuid() == 0 && (::setgid(65534) != 0 || ::setuid(65534) != 0)) ::_exit(2);
    const std::string message = load_error(dir);
    const ssize_t written = ::write(pipe_fds[1], message.data(), message.size());
    ::_exit(written == static_cast<ssize_t>(message.size()) ? 0 : 3);
  }
  ::close(pipe_fds[1]);
  std::string message;
  char buffer[512];
  for (ssize_t n; (n = ::read(pipe_fds[0], buffer, sizeof buffer)) > 0;) {
    message.append(buffer, static_cast<std::size_t>(n));
  }
  ::close(pipe_fds[0]);
  int status = 0;
  ::waitpid(child, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) return "(child failed)";
  return message;
}

TEST(LoadMinariHostile, RefusesAnUnreadableFileAsPermissionDenied) {
  const fs::path dir = dataset("unreadable");
  const fs::path file = dir / "data" / "main_data.hdf5";
  fs::permissions(file, fs::perms::none);
  // The unprivileged child must reach the file through the scratch folders.
  for (fs::path p = dir / "data"; p != scratch_root().parent_path(); p = p.parent_path()) {
    fs::permissions(p, fs::perms::owner_all | fs::perms::group_exec | fs::perms::others_exec);
  }
  fs::permissions(dir / "data" / "metadata.json", fs::perms::owner_read | fs::perms::others_read,
                  fs::perm_options::add);
  EXPECT_THAT(load_error_unprivileged(dir), AllOf(HasSubstr("main_data.hdf5: permission denied"),
                                                  HasSubstr("cannot be read by this user")));
}

}  // namespace
}  // namespace gladius
