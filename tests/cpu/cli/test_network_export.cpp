// gladius export and its writers: the byte formats of safetensors, .npy/.npz (and the zip and
// CRC-32 under them) and ONNX's protobuf, decoded here independently of the writers, and the
// command's refusals (a clear line, a non-zero exit, no output file).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <bit>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "gladius/mlp.hpp"
#include "gladius/network_export.hpp"
#include "host/export/zip_archive.hpp"
#include "tests/cpu/cli/cli_runner.hpp"

namespace gladius {
namespace {

using test::CliResult;
using test::quoted;
using test::run_cli;
using test::ScratchDir;
using ::testing::HasSubstr;

namespace fs = std::filesystem;

std::uint64_t read_le(const std::string& bytes, std::size_t at, int width) {
  if (at + static_cast<std::size_t>(width) > bytes.size()) {
    throw std::out_of_range("read past the end at " + std::to_string(at));
  }
  std::uint64_t v = 0;
  for (int i = 0; i < width; ++i) {
    v |= static_cast<std::uint64_t>(static_cast<unsigned char>(bytes[at + i])) << (8 * i);
  }
  return v;
}

std::vector<float> read_floats(const std::string& bytes, std::size_t at, std::size_t count) {
  std::vector<float> out;
  for (std::size_t i = 0; i < count; ++i) {
    out.push_back(std::bit_cast<float>(static_cast<std::uint32_t>(read_le(bytes, at + 4 * i, 4))));
  }
  return out;
}

// A 3-5-4-2 network whose every parameter is distinct, so a misplaced one shows.
MlpSpec test_spec() {
  return MlpSpec{3, {5, 4}, 2};
}

std::vector<float> test_params(const MlpSpec& spec) {
  const MlpLayout layout(spec);
  std::vector<float> params(layout.stride(), 0.0f);
  for (const LayerSlice& s : layout.layers()) {
    for (int i = 0; i < s.out * s.in; ++i) {
      params[s.weight_offset + static_cast<std::size_t>(i)] = 0.25f * static_cast<float>(i) - 1.5f;
    }
    for (int i = 0; i < s.out; ++i) {
      params[s.bias_offset + static_cast<std::size_t>(i)] = -0.125f * static_cast<float>(i + 1);
    }
  }
  return params;
}

TEST(NetworkExport, SequentialTensorsFollowTheLayout) {
  const MlpSpec spec = test_spec();
  const std::vector<float> params = test_params(spec);
  const std::vector<ExportedTensor> t = sequential_tensors(spec, params);
  ASSERT_EQ(t.size(), 6u);
  const MlpLayout layout(spec);
  const char* names[] = {"0.weight", "0.bias", "2.weight", "2.bias", "4.weight", "4.bias"};
  for (int l = 0; l < 3; ++l) {
    const LayerSlice& s = layout.layers()[static_cast<std::size_t>(l)];
    const ExportedTensor& w = t[2 * static_cast<std::size_t>(l)];
    const ExportedTensor& b = t[2 * static_cast<std::size_t>(l) + 1];
    EXPECT_EQ(w.name, names[2 * l]);
    EXPECT_EQ(b.name, names[2 * l + 1]);
    EXPECT_EQ(w.shape, (std::vector<std::int64_t>{s.out, s.in}));  // nn.Linear: [out, in]
    EXPECT_EQ(b.shape, (std::vector<std::int64_t>{s.out}));
    for (int o = 0; o < s.out; ++o) {
      for (int i = 0; i < s.in; ++i) {
        EXPECT_EQ(w.values[static_cast<std::size_t>(o * s.in + i)],
                  params[s.weight_offset + static_cast<std::size_t>(o * s.in + i)]);
      }
      EXPECT_EQ(b.values[static_cast<std::size_t>(o)],
                params[s.bias_offset + static_cast<std::size_t>(o)]);
    }
  }
  EXPECT_THROW(sequential_tensors(spec, std::vector<float>(10)), std::invalid_argument);
}

TEST(NetworkExport, Crc32MatchesTheCheckValue) {
  // The check value of CRC-32/ISO-HDLC (zip, gzip, PNG) over "123456789".
  EXPECT_EQ(export_detail::crc32("123456789"), 0xCBF43926u);
  EXPECT_EQ(export_detail::crc32(""), 0u);
}

TEST(NetworkExport, SafetensorsLayout) {
  const MlpSpec spec = test_spec();
  const std::vector<ExportedTensor> tensors = sequential_tensors(spec, test_params(spec));
  const std::string bytes = safetensors_bytes(tensors, {{"algo", "off-gladius"}, {"lambda", "1"}});
  const std::uint64_t n = read_le(bytes, 0, 8);
  EXPECT_EQ(n % 8, 0u) << "the header is padded so tensors start 8-byte aligned";
  const std::string text = bytes.substr(8, n);
  EXPECT_EQ(text.front(), '{');
  const nlohmann::json header = nlohmann::json::parse(text);
  EXPECT_EQ(header.at("__metadata__"), (nlohmann::json{{"algo", "off-gladius"}, {"lambda", "1"}}));
  std::uint64_t expected_begin = 0;
  for (const ExportedTensor& t : tensors) {
    const nlohmann::json& entry = header.at(t.name);
    EXPECT_EQ(entry.at("dtype"), "F32");
    EXPECT_EQ(entry.at("shape").get<std::vector<std::int64_t>>(), t.shape);
    const auto offsets = entry.at("data_offsets").get<std::vector<std::uint64_t>>();
    ASSERT_EQ(offsets.size(), 2u);
    // Back to back, in layer order, no gap: what readers check.
    EXPECT_EQ(offsets[0], expected_begin) << t.name;
    EXPECT_EQ(offsets[1] - offsets[0], 4 * t.values.size()) << t.name;
    EXPECT_EQ(read_floats(bytes, 8 + n + offsets[0], t.values.size()), t.values) << t.name;
    expected_begin = offsets[1];
  }
  EXPECT_EQ(bytes.size(), 8 + n + expected_begin) << "the buffer ends with the last tensor";
  EXPECT_EQ(header.size(), tensors.size() + 1);
}

TEST(NetworkExport, SafetensorsRefusesBadTensors) {
  ExportedTensor t{"x", {2, 2}, {1, 2, 3}};
  EXPECT_THROW(safetensors_bytes({t}, {}), std::invalid_argument);
  t.values.push_back(4);
  EXPECT_NO_THROW(safetensors_bytes({t}, {}));
  EXPECT_THROW(safetensors_bytes({t, t}, {}), std::invalid_argument);
  t.name = "__metadata__";
  EXPECT_THROW(safetensors_bytes({t}, {}), std::invalid_argument);
}

// A .npy file: magic, version 1.0, header length, the dict literal, the data.
void check_npy(const std::string& bytes, const ExportedTensor& t, const std::string& shape) {
  ASSERT_GE(bytes.size(), 10u);
  EXPECT_EQ(bytes.substr(0, 6), std::string("\x93NUMPY"));
  EXPECT_EQ(bytes[6], '\x01');
  EXPECT_EQ(bytes[7], '\x00');
  const std::uint64_t header_len = read_le(bytes, 8, 2);
  EXPECT_EQ((10 + header_len) % 64, 0u) << "numpy aligns the data to 64 bytes";
  const std::string header = bytes.substr(10, header_len);
  EXPECT_EQ(header.back(), '\n');
  EXPECT_EQ(header.rfind("{'descr': '<f4', 'fortran_order': False, 'shape': " + shape + ", }", 0),
            0u)
      << header;
  EXPECT_EQ(header.find_first_not_of(' ', header.find('}') + 1), header_len - 1)
      << "only spaces pad the header";
  EXPECT_EQ(bytes.size(), 10 + header_len + 4 * t.values.size());
  EXPECT_EQ(read_floats(bytes, 10 + header_len, t.values.size()), t.values);
}

TEST(NetworkExport, NpyHeaderAndData) {
  const ExportedTensor matrix{"0.weight", {5, 3}, std::vector<float>(15, 0.5f)};
  check_npy(npy_bytes(matrix), matrix, "(5, 3)");
  const ExportedTensor vector{"0.bias", {5}, {1, -2, 3.5f, 0, -0.0f}};
  check_npy(npy_bytes(vector), vector, "(5,)");
  EXPECT_THROW(npy_bytes(ExportedTensor{"x", {2}, {1}}), std::invalid_argument);
}

TEST(NetworkExport, NpzIsAZipOfStoredNpyFiles) {
  const MlpSpec spec = test_spec();
  const std::vector<ExportedTensor> tensors = sequential_tensors(spec, test_params(spec));
  const std::string zip = npz_bytes(tensors);
  // The end of central directory record, then the directory it points to, then each member's
  // local header: the path numpy's zipfile takes.
  const std::size_t eocd = zip.size() - 22;
  ASSERT_EQ(read_le(zip, eocd, 4), 0x06054b50u);
  EXPECT_EQ(read_le(zip, eocd + 8, 2), tensors.size());
  EXPECT_EQ(read_le(zip, eocd + 10, 2), tensors.size());
  const std::uint64_t dir_size = read_le(zip, eocd + 12, 4);
  std::size_t at = read_le(zip, eocd + 16, 4);
  EXPECT_EQ(at + dir_size, eocd);
  for (const ExportedTensor& t : tensors) {
    ASSERT_EQ(read_le(zip, at, 4), 0x02014b50u) << t.name;
    EXPECT_EQ(read_le(zip, at + 10, 2), 0u) << "stored, not deflated";
    const std::uint64_t crc = read_le(zip, at + 16, 4);
    const std::uint64_t size = read_le(zip, at + 20, 4);
    EXPECT_EQ(read_le(zip, at + 24, 4), size);
    const std::uint64_t name_len = read_le(zip, at + 28, 2);
    const std::uint64_t extra_len = read_le(zip, at + 30, 2);
    const std::uint64_t comment_len = read_le(zip, at + 32, 2);
    const std::size_t local = read_le(zip, at + 42, 4);
    EXPECT_EQ(zip.substr(at + 46, name_len), t.name + ".npy");

    ASSERT_EQ(read_le(zip, local, 4), 0x04034b50u) << t.name;
    EXPECT_EQ(read_le(zip, local + 8, 2), 0u);
    EXPECT_EQ(read_le(zip, local + 14, 4), crc);
    EXPECT_EQ(read_le(zip, local + 18, 4), size);
    EXPECT_EQ(read_le(zip, local + 22, 4), size);
    const std::uint64_t local_name = read_le(zip, local + 26, 2);
    const std::uint64_t local_extra = read_le(zip, local + 28, 2);
    EXPECT_EQ(zip.substr(local + 30, local_name), t.name + ".npy");
    const std::string member = zip.substr(local + 30 + local_name + local_extra, size);
    EXPECT_EQ(member, npy_bytes(t));
    EXPECT_EQ(export_detail::crc32(member), crc);
    at += 46 + name_len + extra_len + comment_len;
  }
  EXPECT_EQ(at, eocd);
}

TEST(NetworkExport, ZipRefusesRepeatedNames) {
  export_detail::ZipArchive zip;
  zip.add("a.npy", "x");
  EXPECT_THROW(zip.add("a.npy", "y"), std::invalid_argument);
  EXPECT_THROW(zip.add("", "y"), std::invalid_argument);
}

// A protobuf message decoded into its fields: varints as integers, length-delimited values as
// bytes (a nested message is decoded again from its bytes).
struct Fields {
  std::multimap<int, std::uint64_t> ints;
  std::multimap<int, std::string> bytes;
  std::vector<std::string> all(int field) const {
    std::vector<std::string> out;
    for (auto [it, end] = bytes.equal_range(field); it != end; ++it) out.push_back(it->second);
    return out;
  }
  std::string one(int field) const {
    const std::vector<std::string> v = all(field);
    if (v.size() != 1) throw std::runtime_error("field " + std::to_string(field) + " not unique");
    return v[0];
  }
  std::uint64_t integer(int field) const {
    if (ints.count(field) != 1) throw std::runtime_error("int field not unique");
    return ints.find(field)->second;
  }
};

std::uint64_t varint(const std::string& s, std::size_t& at) {
  std::uint64_t v = 0;
  for (int shift = 0; shift < 64; shift += 7) {
    if (at >= s.size()) throw std::runtime_error("varint past the end");
    const auto byte = static_cast<unsigned char>(s[at++]);
    v |= static_cast<std::uint64_t>(byte & 0x7f) << shift;
    if ((byte & 0x80) == 0) return v;
  }
  throw std::runtime_error("varint too long");
}

Fields decode(const std::string& s) {
  Fields f;
  std::size_t at = 0;
  while (at < s.size()) {
    const std::uint64_t key = varint(s, at);
    const int field = static_cast<int>(key >> 3);
    if ((key & 7) == 0) {
      f.ints.emplace(field, varint(s, at));
    } else if ((key & 7) == 2) {
      const std::uint64_t n = varint(s, at);
      if (at + n > s.size()) throw std::runtime_error("length past the end");
      f.bytes.emplace(field, s.substr(at, n));
      at += n;
    } else {
      throw std::runtime_error("unexpected wire type " + std::to_string(key & 7));
    }
  }
  return f;
}

// The ONNX graph, read back through onnx.proto's field numbers.
TEST(NetworkExport, OnnxModelProto) {
  const MlpSpec spec = test_spec();
  const std::vector<ExportedTensor> tensors = sequential_tensors(spec, test_params(spec));
  const Fields model = decode(onnx_bytes(spec, tensors, {{"lambda", "0.5"}}, "9.8.7"));
  EXPECT_EQ(model.integer(1), 7u);  // ir_version
  EXPECT_EQ(model.one(2), "gladius");
  EXPECT_EQ(model.one(3), "9.8.7");
  const Fields opset = decode(model.one(8));
  EXPECT_EQ(opset.one(1), "");
  EXPECT_EQ(opset.integer(2), 13u);
  const Fields entry = decode(model.one(14));
  EXPECT_EQ(entry.one(1), "lambda");
  EXPECT_EQ(entry.one(2), "0.5");

  const Fields graph = decode(model.one(7));
  std::vector<std::string> ops;
  std::string flowing = "obs";
  for (const std::string& n : graph.all(1)) {
    const Fields node = decode(n);
    ops.push_back(node.one(4));
    const std::vector<std::string> inputs = node.all(1);
    ASSERT_FALSE(inputs.empty());
    EXPECT_EQ(inputs[0], flowing) << "each node reads the one before";
    flowing = node.one(2);
    if (node.one(4) == "Gemm") {
      const std::size_t layer = ops.size() / 2;
      EXPECT_EQ(inputs, (std::vector<std::string>{inputs[0], std::to_string(2 * layer) + ".weight",
                                                  std::to_string(2 * layer) + ".bias"}));
      const Fields attribute = decode(node.one(5));
      EXPECT_EQ(attribute.one(1), "transB");
      EXPECT_EQ(attribute.integer(3), 1u);
      EXPECT_EQ(attribute.integer(20), 2u);  // AttributeType INT
    }
  }
  EXPECT_EQ(ops, (std::vector<std::string>{"Gemm", "Relu", "Gemm", "Relu", "Gemm"}));
  EXPECT_EQ(flowing, "q");

  const std::vector<std::string> initializers = graph.all(5);
  ASSERT_EQ(initializers.size(), tensors.size());
  for (std::size_t i = 0; i < tensors.size(); ++i) {
    const Fields t = decode(initializers[i]);
    EXPECT_EQ(t.one(8), tensors[i].name);
    EXPECT_EQ(t.integer(2), 1u);  // FLOAT
    std::vector<std::int64_t> dims;
    for (auto [it, end] = t.ints.equal_range(1); it != end; ++it) {
      dims.push_back(static_cast<std::int64_t>(it->second));
    }
    EXPECT_EQ(dims, tensors[i].shape);
    EXPECT_EQ(read_floats(t.one(9), 0, tensors[i].values.size()), tensors[i].values);
  }
  // Input and output: float tensors of a symbolic batch and the network's widths.
  for (const auto& [field, name, width] :
       {std::tuple{11, "obs", spec.input_dim}, std::tuple{12, "q", spec.output_dim}}) {
    const Fields value = decode(graph.one(field));
    EXPECT_EQ(value.one(1), name);
    const Fields tensor_type = decode(decode(value.one(2)).one(1));
    EXPECT_EQ(tensor_type.integer(1), 1u);
    const std::vector<std::string> dims = decode(tensor_type.one(2)).all(1);
    ASSERT_EQ(dims.size(), 2u);
    EXPECT_EQ(decode(dims[0]).one(2), "batch");
    EXPECT_EQ(decode(dims[1]).integer(1), static_cast<std::uint64_t>(width));
  }
}

TEST(NetworkExport, OnnxOfALinearModelIsOneGemm) {
  const MlpSpec spec{4, {}, 3};
  const Fields graph =
      decode(decode(onnx_bytes(spec, sequential_tensors(spec, test_params(spec)), {}, "1")).one(7));
  ASSERT_EQ(graph.all(1).size(), 1u);
  EXPECT_EQ(decode(graph.all(1)[0]).one(4), "Gemm");
  EXPECT_EQ(decode(graph.all(1)[0]).one(2), "q");
}

// The command: a trained run's checkpoint in each format, and every refusal.
class ExportCommand : public ::testing::Test {
 protected:
  void SetUp() override {
    scratch_ = std::make_unique<ScratchDir>(
        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    ASSERT_EQ(run("tabular --out " + quoted(dir() / "data") + " --episodes 50").exit_code, 0);
    const CliResult r =
        run("train --dataset " + quoted(dir() / "data") + " --out " + quoted(dir() / "run") +
            " --iters 4 --log-every 2 --hidden 8 --batch 16 --seeds 2");
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  CliResult run(const std::string& args) { return run_cli(args, dir()); }
  const fs::path& dir() const { return scratch_->path(); }
  std::string export_args(const std::string& format, const fs::path& out) const {
    return "export --checkpoint " + quoted(dir() / "run") + " --format " + format + " --out " +
           quoted(out);
  }
  void expect_refusal(const std::string& args, const std::vector<std::string>& needles) {
    const CliResult r = run(args);
    EXPECT_NE(r.exit_code, 0) << args;
    EXPECT_EQ(r.err_lines(), 1) << args << "\nstderr: " << r.err;
    for (const auto& n : needles) EXPECT_THAT(r.err, HasSubstr(n)) << args;
  }

  std::unique_ptr<ScratchDir> scratch_;
};

TEST_F(ExportCommand, WritesEveryFormat) {
  for (const std::string format : {"safetensors", "onnx", "npz"}) {
    const fs::path out = dir() / ("q." + format);
    const CliResult r = run(export_args(format, out) + " --replica 1");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_THAT(r.out, HasSubstr("replica 1"));
    EXPECT_GT(fs::file_size(out), 0u);
  }
  const std::string st = test::read_text(dir() / "q.safetensors");
  const nlohmann::json header = nlohmann::json::parse(st.substr(8, read_le(st, 0, 8)));
  EXPECT_EQ(header.at("__metadata__").at("replica"), "1");
  EXPECT_EQ(header.at("__metadata__").at("network"), "q");
  EXPECT_EQ(header.at("0.weight").at("shape"), (nlohmann::json{8, 6}));  // tabular: 6 states
  // Only the files asked for: no temporaries.
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir())) names.push_back(e.path().filename());
  for (const std::string& n : names) EXPECT_EQ(n.find(".tmp."), std::string::npos) << n;
}

TEST_F(ExportCommand, RefusesBadInputWithoutWriting) {
  const fs::path out = dir() / "q.onnx";
  expect_refusal(export_args("tflite", out), {"--format", "tflite", "safetensors, onnx or npz"});
  expect_refusal("export --checkpoint " + quoted(dir() / "missing.gckpt") + " --format npz --out " +
                     quoted(out),
                 {"missing.gckpt"});
  expect_refusal(export_args("onnx", out) + " --replica 2", {"--replica 2", "replicas 0..1"});
  expect_refusal(export_args("onnx", out) + " --replica -1", {"--replica"});
  expect_refusal(export_args("onnx", out) + " --network policy", {"--network policy", "q, xi"});
  expect_refusal(export_args("onnx", dir()), {"is a folder"});
  EXPECT_FALSE(fs::exists(out));

  // An existing file is kept unless --force.
  ASSERT_EQ(run(export_args("onnx", out)).exit_code, 0);
  std::ofstream(out, std::ios::trunc) << "keep me";
  expect_refusal(export_args("onnx", out), {"already exists", "--force"});
  EXPECT_EQ(test::read_text(out), "keep me");
  ASSERT_EQ(run(export_args("onnx", out) + " --network xi --force").exit_code, 0);
  EXPECT_NE(test::read_text(out), "keep me");
}

}  // namespace
}  // namespace gladius
