// load_checkpoint on crafted files: a valid checkpoint is taken apart, one header value or
// float changed, and put back together with a correct checksum, so that each case reaches the
// check it is about. Every one must be refused naming the file and the defect, before any
// allocation the file cannot back.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "gladius/checkpoint.hpp"
#include "host/core/binary_file_format.hpp"

namespace gladius {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using ::testing::AllOf;
using ::testing::HasSubstr;

constexpr std::size_t kFixed = 8 + 4 + 8;  // magic, version, header length

fs::path scratch() {
  const fs::path dir =
      fs::temp_directory_path() / ("gladius-ckpt-hostile-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

// Two replicas of a 4-8-2 Q network and a 4-2 xi network.
Checkpoint valid_checkpoint() {
  Checkpoint c;
  OffGladiusConfig config;
  config.hidden = {8};
  config.replicas = {ReplicaConfig{1, 1e-3f, 1e-3f, 0.5f}, ReplicaConfig{2, 1e-3f, 1e-3f, 1.0f}};
  c.config = config;
  c.state.iteration = 12;
  c.state.replicas = 2;
  auto network = [](const char* name, const MlpSpec& spec, float params, float m, float v) {
    NetworkState n;
    n.name = name;
    n.spec = spec;
    n.adam_step = 12;
    const std::size_t total = 2 * MlpLayout(spec).stride();
    n.params.assign(total, params);
    n.adam_m.assign(total, m);
    n.adam_v.assign(total, v);
    return n;
  };
  c.state.networks = {network("q", MlpSpec{4, {8}, 2}, 0.5f, -0.25f, 0.125f),
                      network("xi", MlpSpec{4, {}, 2}, 0.75f, 0.0f, 0.0625f)};
  return c;
}

std::string read_bytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// A checkpoint file's parts, editable.
struct Parts {
  json header;
  std::string floats;  // every replica section, as stored
};

Parts take_apart(const std::string& bytes) {
  std::uint64_t header_size = 0;
  std::memcpy(&header_size, bytes.data() + 12, sizeof(header_size));
  Parts p;
  p.header = json::parse(bytes.substr(kFixed, header_size));
  p.floats = bytes.substr(kFixed + header_size, bytes.size() - kFixed - header_size - 8);
  return p;
}

std::string put_together(const std::string& header_text, const std::string& floats) {
  std::string out = "GLADCKPT";
  append_bytes(out, kCheckpointVersion);
  append_bytes(out, static_cast<std::uint64_t>(header_text.size()));
  out += header_text + floats;
  append_bytes(out, fnv1a64(out.data(), out.size()));
  return out;
}

class CheckpointHostile : public ::testing::Test {
 protected:
  void SetUp() override {
    save_checkpoint(valid_, valid_checkpoint());
    parts_ = take_apart(read_bytes(valid_));
  }
  void TearDown() override { fs::remove_all(dir_); }

  // The message of loading `bytes`, or "(loaded)" when it loads.
  std::string error_of(const std::string& bytes) {
    const fs::path file = dir_ / "crafted.gckpt";
    std::ofstream(file, std::ios::binary | std::ios::trunc) << bytes;
    try {
      load_checkpoint(file);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "(loaded)";
  }
  // Loads the valid checkpoint with `edit` applied to its header.
  std::string header_error(const std::function<void(json&)>& edit) {
    Parts p = parts_;
    edit(p.header);
    return error_of(put_together(p.header.dump(), p.floats));
  }

  fs::path dir_ = scratch();
  fs::path valid_ = dir_ / "valid.gckpt";
  Parts parts_;
};

TEST_F(CheckpointHostile, TheTakenApartFileLoadsWhenPutBackUnchanged) {
  EXPECT_EQ(error_of(put_together(parts_.header.dump(), parts_.floats)), "(loaded)");
}

TEST_F(CheckpointHostile, AReplicaCountWhoseSizeProductWrapsIsRefused) {
  // replicas x 3 x (q_stride + xi_stride) wraps modulo 2^64 to the true float count, which
  // passed the old size check and then read past the buffer.
  const std::uint64_t per_replica = 3 * (parts_.header["q_stride"].get<std::uint64_t>() +
                                         parts_.header["xi_stride"].get<std::uint64_t>());
  // With per_replica = 2^a x odd, (2 + 2^(64 - a)) x per_replica = 2 x per_replica + odd x 2^64:
  // modulo 2^64 exactly the two replicas the file holds.
  const int a = std::countr_zero(per_replica);
  const std::uint64_t wrapping = 2 + (std::uint64_t{1} << (64 - a));
  ASSERT_EQ(wrapping * per_replica, 2 * per_replica);  // unsigned arithmetic wraps, as intended
  const std::string message = header_error([&](json& h) { h["replicas"] = wrapping; });
  EXPECT_THAT(message, AllOf(HasSubstr("crafted.gckpt"), HasSubstr("header is invalid"),
                             HasSubstr("replicas is"), HasSubstr("outside [1, 1048576]")));
}

TEST_F(CheckpointHostile, ReplicaSectionsMustMatchTheReplicaSettings) {
  EXPECT_THAT(header_error([](json& h) { h["replicas"] = 1; }),
              AllOf(HasSubstr("1 replica sections but settings for 2 replicas")));
  // One replica's sections fewer than the header says: the size check, not a read past the end.
  Parts p = parts_;
  p.floats.resize(p.floats.size() / 2);
  EXPECT_THAT(error_of(put_together(p.header.dump(), p.floats)),
              AllOf(HasSubstr("does not match its header"), HasSubstr("2 replicas")));
}

TEST_F(CheckpointHostile, HeaderValuesOutOfRangeAreRefused) {
  struct Case {
    std::function<void(json&)> edit;
    const char* message;
  };
  const Case cases[] = {
      {[](json& h) { h["config"]["gamma"] = 7; }, "gamma = 7 is invalid"},
      {[](json& h) { h["config"]["replicas"][1]["lambda"] = 0; }, "replica[1].lambda = 0"},
      {[](json& h) { h["config"]["replicas"][0]["lambda"] = -1.5; }, "replica[0].lambda = -1.5"},
      {[](json& h) { h["config"]["batch"] = 4294967303; }, "batch is 4294967303, outside"},
      {[](json& h) { h["config"]["xi_steps"] = 0; }, "xi_steps = 0 is invalid"},
      {[](json& h) { h["config"]["iterations"] = -5; }, "iterations = -5 is invalid"},
      {[](json& h) { h["config"]["adam_eps"] = 1e300; }, "adam_eps is 1e+300, not a finite float"},
      {[](json& h) { h["config"]["replicas"][0]["seed"] = -1; }, "seed is -1, outside"},
      {[](json& h) { h["iteration"] = -1; }, "iteration is -1, outside"},
      {[](json& h) {
         h["q_spec"]["hidden"] = {8, 100000};
       },
       "hidden[1] is 100000, outside"},
      {[](json& h) { h["q_spec"]["input_dim"] = 4294967300; }, "input_dim is 4294967300"},
      {[](json& h) { h["xi_spec"]["input_dim"] = 5; }, "read different observation sizes"},
      {[](json& h) { h["q_stride"] = -1; }, "q_stride is -1, outside"},
      {[](json& h) { h["algo"] = "dqn"; }, "algo is 'dqn'"},
      {[](json& h) { h["config"].erase("gamma"); }, "gamma is missing"},
      {[](json& h) { h["config"]["schedule"] = 3; }, "schedule must be a string"},
  };
  for (const Case& c : cases) {
    EXPECT_THAT(header_error(c.edit), AllOf(HasSubstr("crafted.gckpt"), HasSubstr(c.message)))
        << c.message;
  }
}

TEST_F(CheckpointHostile, NonFiniteWeightsAndNegativeSecondMomentsAreRefused) {
  const std::size_t q_stride = parts_.header["q_stride"].get<std::size_t>();
  auto with_float = [&](std::size_t index, float value) {
    Parts p = parts_;
    std::memcpy(p.floats.data() + index * sizeof(float), &value, sizeof(value));
    return error_of(put_together(p.header.dump(), p.floats));
  };
  EXPECT_THAT(with_float(3, std::nanf("")),
              AllOf(HasSubstr("replica 0 q params value 3 is nan"), HasSubstr("finite")));
  EXPECT_THAT(with_float(q_stride + 1, std::numeric_limits<float>::infinity()),
              HasSubstr("replica 0 q Adam m value 1 is inf"));
  EXPECT_THAT(with_float(2 * q_stride, -1.0f),
              AllOf(HasSubstr("replica 0 q Adam v value 0 is -1"), HasSubstr("non-negative")));
}

TEST_F(CheckpointHostile, NonFiniteMetricSumsAndAnUnlistedNetworkAreRefused) {
  const std::size_t q_stride = parts_.header["q_stride"].get<std::size_t>();
  const std::size_t xi_stride = parts_.header["xi_stride"].get<std::size_t>();
  Parts p = parts_;
  const float nan = std::nanf("");
  std::memcpy(p.floats.data() + (3 * q_stride + 3 * xi_stride + 2) * sizeof(float), &nan,
              sizeof(nan));
  EXPECT_THAT(error_of(put_together(p.header.dump(), p.floats)),
              AllOf(HasSubstr("replica 0 metric sums value 2 is nan"), HasSubstr("finite")));
  EXPECT_THAT(header_error([](json& h) {
                h["networks"] = {"q", "q"};
              }),
              HasSubstr("lists 'q' twice"));
  EXPECT_THAT(header_error([](json& h) {
                h["networks"] = {"q", "nu"};
              }),
              HasSubstr("nu_spec is missing"));
  EXPECT_THAT(header_error([](json& h) { h["networks"] = {"Q/../x"}; }),
              HasSubstr("not a network name"));
  EXPECT_THAT(header_error([](json& h) { h["metric_slots"] = 3; }),
              HasSubstr("metric_slots is 3, outside"));
}

TEST_F(CheckpointHostile, DamagedFramingIsRefused) {
  const std::string bytes = read_bytes(valid_);
  // A header length past the end of the file.
  std::string long_header = bytes;
  const std::uint64_t huge = std::uint64_t{1} << 62;
  std::memcpy(long_header.data() + 12, &huge, sizeof(huge));
  const std::uint64_t sum = fnv1a64(long_header.data(), long_header.size() - 8);
  std::memcpy(long_header.data() + long_header.size() - 8, &sum, sizeof(sum));
  EXPECT_THAT(error_of(long_header), HasSubstr("header length 4611686018427387904 is invalid"));
  // A header nested 50 000 levels deep.
  std::string deep = "{\"algo_settings\": ";
  for (int i = 0; i < 50000; ++i) deep += "[";
  EXPECT_THAT(error_of(put_together(deep, parts_.floats)),
              AllOf(HasSubstr("header is invalid"), HasSubstr("levels deep")));
  EXPECT_THAT(error_of(put_together("[1, 2]", parts_.floats)), HasSubstr("not a JSON object"));
  EXPECT_THAT(error_of(bytes.substr(0, 10)), HasSubstr("not a gladius checkpoint"));
}

TEST_F(CheckpointHostile, NonRegularFilesAreRefusedByName) {
  const fs::path fifo = dir_ / "fifo.gckpt";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  try {
    load_checkpoint(fifo);  // would block forever in open() without the check
    ADD_FAILURE() << "a FIFO loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr("fifo.gckpt"), HasSubstr("is a FIFO")));
  }
}

TEST_F(CheckpointHostile, AnIterationNumberBeyond64BitsInARunFolderIsNamed) {
  const fs::path run = dir_ / "run";
  fs::create_directories(run);
  fs::copy_file(valid_, run / "checkpoint-12.gckpt");
  fs::copy_file(valid_, run / "checkpoint-99999999999999999999.gckpt");
  try {
    resolve_checkpoint(run);
    ADD_FAILURE() << "resolved";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr("checkpoint-99999999999999999999.gckpt"),
                                HasSubstr("does not fit 64 bits")));
  }
  fs::remove(run / "checkpoint-99999999999999999999.gckpt");
  EXPECT_EQ(resolve_checkpoint(run).filename(), "checkpoint-12.gckpt");
}

}  // namespace
}  // namespace gladius
