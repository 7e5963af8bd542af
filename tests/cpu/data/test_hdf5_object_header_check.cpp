// The check of an object header's attribute storage made before HDF5 looks a root attribute up
// (host/data/hdf5_object_header_check.hpp): Minari 0.4 files as h5py writes them pass, with
// their root attributes in the header (the default format) or in a fractal heap (h5py's
// track_order=True, as Minari 0.4 created its files), and load as before; each kind of damage
// is refused with a message naming what is wrong, found by patching bytes located by parsing
// the file that the test writes; and the group the fuzzer found is flagged. The episodes'
// datasets, checked the same way before HDF5 opens them, pass in every layout h5py writes, and
// damage to their datatype, dataspace, fill value or layout is refused by name, as is the
// dataset the fuzzer found.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/dataset.hpp"
#include "host/data/hdf5_object_header_check.hpp"
#include "tests/cpu/data/hdf5_test_id.hpp"

namespace gladius {
namespace {

namespace fs = std::filesystem;
using data_detail::check_attribute_storage;
using data_detail::check_object_header;
using data_detail::find_root_object_header;
using data_detail::Hdf5Addressing;
using ::testing::AllOf;
using ::testing::HasSubstr;

const fs::path kFixtures = fs::path(GLADIUS_TEST_DATA_DIR) / "minari";
const fs::path kRegressions = fs::path(GLADIUS_TEST_DATA_DIR).parent_path().parent_path() / "fuzz" /
                              "regressions" / "fuzz_minari_reader";
const fs::path kRegression = kRegressions / "attribute-message-past-header.hdf5";
constexpr const char* kRoot = "the root group's object header";

fs::path scratch_root() {
  return fs::temp_directory_path() / ("gladius-object-header-" + std::to_string(::getpid()));
}
class RemoveScratch : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(scratch_root(), ec);
  }
};
const auto* const kRemoveScratch = ::testing::AddGlobalTestEnvironment(new RemoveScratch);

// A dataset folder of the Minari 0.4 layout: data/main_data.hdf5 and no metadata.json.
fs::path scratch(const std::string& name) {
  const fs::path dir = scratch_root() / name;
  fs::remove_all(dir);
  fs::create_directories(dir / "data");
  return dir;
}
fs::path main_file(const fs::path& dir) {
  return dir / "data" / "main_data.hdf5";
}

using Id = test::Hdf5Id;

// How the episodes' datasets are stored: HDF5's default (contiguous), as h5py writes them
// given chunks and compression (chunked in rows of 2, gzip, a fill value, rows unlimited), or
// in their headers (compact).
enum class Layout { kContiguous, kChunkedGzip, kCompact };

void write(hid_t group, const char* name, hid_t type, std::vector<hsize_t> dims, const void* data,
           Layout layout = Layout::kContiguous) {
  std::vector<hsize_t> max_dims = dims;
  if (layout == Layout::kChunkedGzip) max_dims[0] = H5S_UNLIMITED;
  const Id space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), max_dims.data()));
  const Id create(H5Pcreate(H5P_DATASET_CREATE));
  if (layout == Layout::kChunkedGzip) {
    std::vector<hsize_t> chunk = dims;
    chunk[0] = 2;
    H5Pset_chunk(create, static_cast<int>(chunk.size()), chunk.data());
    H5Pset_deflate(create, 4);
    const std::vector<unsigned char> zero(H5Tget_size(type), 0);
    H5Pset_fill_value(create, type, zero.data());
  } else if (layout == Layout::kCompact) {
    H5Pset_layout(create, H5D_COMPACT);
  }
  const Id dataset(H5Dcreate2(group, name, type, space, H5P_DEFAULT, create, H5P_DEFAULT));
  H5Dwrite(dataset, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
}

// h5py's bool: an enum over int8 of FALSE = 0 and TRUE = 1.
hid_t h5py_bool() {
  const hid_t type = H5Tenum_create(H5T_STD_I8LE);
  const std::int8_t no = 0, yes = 1;
  H5Tenum_insert(type, "FALSE", &no);
  H5Tenum_insert(type, "TRUE", &yes);
  return type;
}

// One CartPole-shaped episode of `steps` steps, terminated on its last; its flags are h5py
// bools, as Minari writes them, and its group holds one more dataset, of a compound type, that
// the loader does not read.
void write_episode(hid_t file, const char* name, hsize_t steps,
                   Layout layout = Layout::kContiguous) {
  const Id group(H5Gcreate2(file, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  const std::vector<float> obs(4 * (steps + 1), 0.25f);
  std::vector<std::int64_t> actions(steps, 1);
  const std::vector<double> rewards(steps, 1.0);
  std::vector<std::int8_t> term(steps, 0), trunc(steps, 0);
  term.back() = 1;
  write(group, "observations", H5T_NATIVE_FLOAT, {steps + 1, 4}, obs.data(), layout);
  write(group, "actions", H5T_NATIVE_INT64, {steps}, actions.data(), layout);
  write(group, "rewards", H5T_NATIVE_DOUBLE, {steps}, rewards.data(), layout);
  const Id flag(h5py_bool());
  write(group, "terminations", flag, {steps}, term.data(), layout);
  write(group, "truncations", flag, {steps}, trunc.data(), layout);
  struct Info {
    std::int32_t lives;
    double score;
  };
  const Id info(H5Tcreate(H5T_COMPOUND, sizeof(Info)));
  H5Tinsert(info, "lives", HOFFSET(Info, lives), H5T_NATIVE_INT32);
  H5Tinsert(info, "score", HOFFSET(Info, score), H5T_NATIVE_DOUBLE);
  const std::vector<Info> infos(steps, Info{3, 0.5});
  write(group, "infos", info, {steps}, infos.data(), layout);
}

void string_attribute(hid_t object, const char* name, const std::string& value) {
  const Id type(H5Tcopy(H5T_C_S1));
  H5Tset_size(type, H5T_VARIABLE);
  H5Tset_cset(type, H5T_CSET_UTF8);
  const Id scalar(H5Screate(H5S_SCALAR));
  const Id attr(H5Acreate2(object, name, type, scalar, H5P_DEFAULT, H5P_DEFAULT));
  const char* text = value.c_str();
  H5Awrite(attr, type, &text);
}

void integer_attribute(hid_t object, const char* name, std::int64_t value) {
  const Id scalar(H5Screate(H5S_SCALAR));
  const Id attr(H5Acreate2(object, name, H5T_STD_I64LE, scalar, H5P_DEFAULT, H5P_DEFAULT));
  H5Awrite(attr, H5T_NATIVE_INT64, &value);
}

// A bool, as early Minari versions wrote their flatten_observation flag.
void bool_attribute(hid_t object, const char* name, bool value) {
  const Id type(h5py_bool());
  const Id scalar(H5Screate(H5S_SCALAR));
  const Id attr(H5Acreate2(object, name, type, scalar, H5P_DEFAULT, H5P_DEFAULT));
  const std::int8_t stored = value ? 1 : 0;
  H5Awrite(attr, type, &stored);
}

struct Options {
  bool track_order = false;  // h5py's track_order=True: v2 headers, dense beyond 8 attributes
  int extra_attributes = 0;  // more string attributes, to grow the dense store
  hsize_t user_block = 0;
  bool large_attribute = false;  // one attribute too large for a heap block
  Layout layout = Layout::kContiguous;
  bool latest_format = false;  // h5py's libver="latest"
};
Options tracking_order(int extra_attributes = 0) {
  Options o;
  o.track_order = true;
  o.extra_attributes = extra_attributes;
  return o;
}

// A Minari 0.4 dataset as its create_dataset_from_buffers wrote it with h5py: two episodes
// (5 steps), then the metadata as root attributes, strings variable-length and UTF-8.
fs::path minari04(const std::string& name, const Options& o = {}) {
  const fs::path dir = scratch(name);
  const Id create(H5Pcreate(H5P_FILE_CREATE));
  if (o.track_order) {
    H5Pset_link_creation_order(create, H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED);
    H5Pset_attr_creation_order(create, H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED);
  }
  if (o.user_block > 0) H5Pset_userblock(create, o.user_block);
  const Id access(H5Pcreate(H5P_FILE_ACCESS));
  if (o.latest_format) H5Pset_libver_bounds(access, H5F_LIBVER_LATEST, H5F_LIBVER_LATEST);
  const Id file(H5Fcreate(main_file(dir).c_str(), H5F_ACC_TRUNC, create, access));
  write_episode(file, "episode_0", 2, o.layout);
  write_episode(file, "episode_1", 3, o.layout);
  integer_attribute(file, "total_episodes", 2);
  integer_attribute(file, "total_steps", 5);
  string_attribute(file, "env_spec", R"({"id": "CartPole-v1", "max_episode_steps": 500})");
  string_attribute(file, "dataset_id", "gladius/" + name + "-v0");
  string_attribute(file, "action_space",
                   R"({"type": "Discrete", "dtype": "int64", "start": 0, "n": 2})");
  string_attribute(file, "observation_space",
                   R"({"type": "Box", "dtype": "float32", "shape": [4], )"
                   R"("low": [-4.8, -Infinity, -0.42, -Infinity], )"
                   R"("high": [4.8, Infinity, 0.42, Infinity]})");
  string_attribute(file, "algorithm_name", "hand-written");
  string_attribute(file, "author", "gladius");
  string_attribute(file, "author_email", "gladius@example.org");
  string_attribute(file, "code_permalink", "https://example.org/gladius");
  string_attribute(file, "minari_version", "0.4.3");
  bool_attribute(file, "flatten_observation", false);
  for (int i = 0; i < o.extra_attributes; ++i) {
    string_attribute(file, ("note_" + std::to_string(i)).c_str(), std::string(40, 'n'));
  }
  if (o.large_attribute) {
    // 8000 bytes: more than a dense store's heap blocks take, kept whole beside them.
    const std::vector<double> values(1000, 0.5);
    const hsize_t n = values.size();
    const Id space(H5Screate_simple(1, &n, nullptr));
    const Id attr(H5Acreate2(file, "ref_scores", H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT));
    H5Awrite(attr, H5T_NATIVE_DOUBLE, values.data());
  }
  return dir;
}

std::string read_bytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void write_bytes(const fs::path& file, const std::string& bytes) {
  std::ofstream(file, std::ios::binary | std::ios::trunc) << bytes;
}

std::uint64_t field(const std::string& bytes, std::uint64_t at, std::size_t size) {
  std::uint64_t v = 0;
  for (std::size_t i = size; i-- > 0;) v = (v << 8) | static_cast<unsigned char>(bytes.at(at + i));
  return v;
}
void set_field(std::string& bytes, std::uint64_t at, std::size_t size, std::uint64_t v) {
  for (std::size_t i = 0; i < size; ++i) {
    bytes.at(at + i) = static_cast<char>((v >> (8 * i)) & 0xff);
  }
}

// The addressing HDF5 reads from the file's superblock.
Hdf5Addressing addressing_of(const fs::path& file) {
  const Id f(H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  const Id create(H5Fget_create_plist(f));
  Hdf5Addressing at;
  hsize_t base = 0;
  H5Pget_sizes(create, &at.address_bytes, &at.length_bytes);
  H5Pget_userblock(create, &base);
  at.base = base;
  at.file_bytes = fs::file_size(file);
  return at;
}

std::uint64_t root_address(const fs::path& file, const Hdf5Addressing& at) {
  std::uint64_t address = 0;
  const std::string problem = find_root_object_header(file, at, address);
  if (!problem.empty()) throw std::runtime_error(problem);
  return address;
}

// The root check as the loader runs it; the addressing is read before any patch (a patched
// header may keep HDF5 from opening the file).
std::string check_root(const fs::path& file, Hdf5Addressing at) {
  at.file_bytes = fs::file_size(file);
  return check_attribute_storage(file, at, root_address(file, at), kRoot);
}

// The messages of an object header, found by following its chunks as the format lays them out
// (for the test to patch; the files it parses are the valid ones it wrote).
struct Message {
  unsigned type;
  std::uint64_t header_at;  // file offset of the message's header
  std::uint64_t data_at;    // ... and of its data
  std::uint64_t size;
  std::uint64_t chunk_at;   // file offset where its chunk's messages begin
  std::uint64_t chunk_end;  // ... and end
};
struct Header {
  bool v2 = false;
  std::uint64_t start = 0;
  std::vector<Message> messages;
};

Header parse_header(const std::string& bytes, const Hdf5Addressing& at, std::uint64_t address) {
  Header h;
  h.start = at.base + address;
  std::vector<std::pair<std::uint64_t, std::uint64_t>> chunks;  // messages' begin and end
  std::size_t header_bytes = 8;
  if (bytes.at(h.start) == 1) {
    const std::uint64_t size = field(bytes, h.start + 8, 4);
    chunks.emplace_back(h.start + 16, h.start + 16 + size);
  } else {
    if (bytes.compare(h.start, 4, "OHDR") != 0) throw std::runtime_error("no object header");
    h.v2 = true;
    const auto flags = static_cast<unsigned char>(bytes.at(h.start + 5));
    std::uint64_t p = h.start + 6 + ((flags & 0x20) ? 16 : 0) + ((flags & 0x10) ? 4 : 0);
    const std::size_t size_bytes = std::size_t{1} << (flags & 3);
    const std::uint64_t size = field(bytes, p, size_bytes);
    p += size_bytes;
    chunks.emplace_back(p, p + size);
    header_bytes = 4 + ((flags & 0x04) ? 2 : 0);
  }
  for (std::size_t c = 0; c < chunks.size(); ++c) {
    for (std::uint64_t p = chunks[c].first; chunks[c].second - p >= header_bytes;) {
      Message m;
      m.type = static_cast<unsigned>(h.v2 ? field(bytes, p, 1) : field(bytes, p, 2));
      m.size = field(bytes, p + (h.v2 ? 1 : 2), 2);
      m.header_at = p;
      m.data_at = p + header_bytes;
      m.chunk_at = chunks[c].first;
      m.chunk_end = chunks[c].second;
      if (m.type == 0x10) {
        const std::uint64_t chunk = at.base + field(bytes, m.data_at, at.address_bytes);
        const std::uint64_t length = field(bytes, m.data_at + at.address_bytes, at.length_bytes);
        chunks.emplace_back(h.v2 ? chunk + 4 : chunk, h.v2 ? chunk + length - 4 : chunk + length);
      }
      h.messages.push_back(m);
      p = m.data_at + m.size;
    }
  }
  return h;
}

const Message& find_message(const Header& h, unsigned type, std::size_t nth = 0) {
  for (const Message& m : h.messages) {
    if (m.type == type && nth-- == 0) return m;
  }
  throw std::runtime_error("the header has no such message");
}

// The attribute message of the root header named `name` (compact storage).
const Message& attribute_named(const std::string& bytes, const Header& h, const std::string& name) {
  for (const Message& m : h.messages) {
    if (m.type != 0x0C) continue;
    const std::uint64_t name_at = m.data_at + (bytes.at(m.data_at) == 3 ? 9 : 8);
    if (bytes.compare(name_at, name.size() + 1, std::string(name.c_str(), name.size() + 1)) == 0) {
      return m;
    }
  }
  throw std::runtime_error("no attribute message named " + name);
}

std::size_t index_of(const Header& h, const Message& m) {
  return static_cast<std::size_t>(&m - h.messages.data());
}

// File offsets of the fractal heap and the name index that the attribute info message of a
// header names.
struct DenseStore {
  std::uint64_t heap, name_index;
};
DenseStore dense_store(const std::string& bytes, const Hdf5Addressing& at, const Header& h) {
  const Message& info = find_message(h, 0x15);
  const std::uint64_t heap_at = info.data_at + 2 + ((bytes.at(info.data_at + 1) & 1) ? 2 : 0);
  return {at.base + field(bytes, heap_at, at.address_bytes),
          at.base + field(bytes, heap_at + at.address_bytes, at.address_bytes)};
}

std::string load_error(const fs::path& dir) {
  try {
    load_minari(dir);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "(loaded without error)";
}

TEST(Hdf5ObjectHeaderCheck, AMinari04FileWithRootAttributesInItsHeaderPassesAndLoads) {
  const fs::path dir = minari04("compact");
  const Hdf5Addressing at = addressing_of(main_file(dir));
  const Header h = parse_header(read_bytes(main_file(dir)), at, root_address(main_file(dir), at));
  ASSERT_FALSE(h.v2);  // the default format: a version-1 header
  EXPECT_EQ(check_root(main_file(dir), at), "");
  MinariMetadata meta;
  const Dataset d = load_minari(dir, &meta);
  EXPECT_EQ(d.size(), 5);
  EXPECT_EQ(meta.dataset_id, "gladius/compact-v0");
  EXPECT_EQ(meta.env_id, "CartPole-v1");
}

TEST(Hdf5ObjectHeaderCheck, AMinari04FileWithDenseRootAttributesPassesAndLoads) {
  // Minari 0.4 created its files with track_order=True: a version-2 header, and with more than
  // 8 attributes a fractal heap and name index holding them instead of the header.
  const fs::path dir = minari04("dense", tracking_order());
  const std::string bytes = read_bytes(main_file(dir));
  const Hdf5Addressing at = addressing_of(main_file(dir));
  const Header h = parse_header(bytes, at, root_address(main_file(dir), at));
  ASSERT_TRUE(h.v2);
  const DenseStore store = dense_store(bytes, at, h);
  ASSERT_LT(store.heap, bytes.size()) << "the attributes are not in a fractal heap";
  EXPECT_EQ(bytes.compare(store.heap, 4, "FRHP"), 0);
  EXPECT_EQ(check_root(main_file(dir), at), "");
  MinariMetadata meta;
  EXPECT_EQ(load_minari(dir, &meta).size(), 5);
  EXPECT_EQ(meta.dataset_id, "gladius/dense-v0");
}

TEST(Hdf5ObjectHeaderCheck, ManyDenseAttributesAcrossHeapBlocksAndIndexNodesPass) {
  // 300 attributes: the heap grows an indirect root block over many direct blocks, and the
  // name index internal nodes over its leaves; one attribute is a huge heap object.
  Options o = tracking_order(300);
  o.large_attribute = true;
  const fs::path dir = minari04("dense-many", o);
  const std::string bytes = read_bytes(main_file(dir));
  const Hdf5Addressing at = addressing_of(main_file(dir));
  const Header h = parse_header(bytes, at, root_address(main_file(dir), at));
  const auto [heap, index] = dense_store(bytes, at, h);
  ASSERT_EQ(bytes.compare(heap, 4, "FRHP"), 0);
  ASSERT_EQ(bytes.compare(index, 4, "BTHD"), 0);
  // The heap header's current root rows (its last field before the checksum) and the index's
  // depth.
  EXPECT_GT(field(bytes, heap + 146 - 6, 2), 0u) << "the heap's root is still a direct block";
  EXPECT_GT(field(bytes, index + 12, 2), 0u) << "the name index is a single leaf";
  EXPECT_EQ(check_root(main_file(dir), at), "");
  EXPECT_EQ(load_minari(dir).size(), 5);
}

TEST(Hdf5ObjectHeaderCheck, TheMinari04FixturePasses) {
  // Written by h5py (libver v108): a version-2 superblock and header, attributes dense.
  const fs::path file = kFixtures / "minari04-acrobot-tiny" / "data" / "main_data.hdf5";
  EXPECT_EQ(check_root(file, addressing_of(file)), "");
}

TEST(Hdf5ObjectHeaderCheck, AFileWithAUserBlockPasses) {
  // Addresses count from the end of the user block, where the superblock is.
  Options o;
  o.user_block = 512;
  const fs::path dir = minari04("user-block", o);
  const Hdf5Addressing at = addressing_of(main_file(dir));
  ASSERT_EQ(at.base, 512u);
  EXPECT_EQ(check_root(main_file(dir), at), "");
  EXPECT_EQ(load_minari(dir).size(), 5);
}

TEST(Hdf5ObjectHeaderCheck, RefusesAnAttributeMessageRunningPastItsChunk) {
  const fs::path dir = minari04("past-chunk");
  const fs::path file = main_file(dir);
  const Hdf5Addressing at = addressing_of(file);
  std::string bytes = read_bytes(file);
  const Header h = parse_header(bytes, at, root_address(file, at));
  const Message& m = attribute_named(bytes, h, "observation_space");
  const std::uint64_t left = m.chunk_end - m.data_at;
  set_field(bytes, m.header_at + 2, 2, left + 8);
  write_bytes(file, bytes);
  EXPECT_THAT(
      check_root(file, at),
      AllOf(HasSubstr(std::string(kRoot) + " (at byte " + std::to_string(h.start) + ") is damaged"),
            HasSubstr("attribute message " + std::to_string(index_of(h, m)) + " claims " +
                      std::to_string(left + 8) + " bytes but its header chunk has " +
                      std::to_string(left) + " left")));
  // HDF5 refuses this header itself when it opens the file; either way the load fails cleanly.
  EXPECT_THAT(load_error(dir), HasSubstr("main_data.hdf5"));
}

TEST(Hdf5ObjectHeaderCheck, RefusesAnAttributeWhosePartsExceedItsSize) {
  // The damage the fuzzer found in an episode group, here in the root group: the dataspace's
  // stated size reaches far past the message. HDF5 opens the file; the check stops the load.
  const fs::path dir = minari04("parts-too-large");
  const fs::path file = main_file(dir);
  const Hdf5Addressing at = addressing_of(file);
  std::string bytes = read_bytes(file);
  const Header h = parse_header(bytes, at, root_address(file, at));
  const Message& m = attribute_named(bytes, h, "action_space");
  set_field(bytes, m.data_at + 6, 2, 2568);
  write_bytes(file, bytes);
  EXPECT_THAT(
      load_error(dir),
      AllOf(HasSubstr("main_data.hdf5: the root group's object header (at byte"),
            HasSubstr("is damaged: attribute message " + std::to_string(index_of(h, m)) +
                      " claims a 13-byte name"),
            HasSubstr("a 2568-byte dataspace"), HasSubstr("but holds " + std::to_string(m.size))));
}

TEST(Hdf5ObjectHeaderCheck, RefusesAttributesHdf5WouldDecodePastTheirBytes) {
  const fs::path dir = minari04("values-too-long");
  const fs::path file = main_file(dir);
  const Hdf5Addressing at = addressing_of(file);
  const std::string original = read_bytes(file);
  const Header h = parse_header(original, at, root_address(file, at));
  const Message& steps = attribute_named(original, h, "total_steps");
  // Version 1: an 8-byte header, the name padded to 16, then the datatype (its size at 4).
  const std::uint64_t type_at = steps.data_at + 8 + 16;
  auto refusal = [&](const std::function<void(std::string&)>& patch) {
    std::string bytes = original;
    patch(bytes);
    write_bytes(file, bytes);
    return load_error(dir);
  };
  // A value longer than the message.
  EXPECT_THAT(refusal([&](std::string& b) { set_field(b, type_at + 4, 4, 4000); }),
              AllOf(HasSubstr("(\"total_steps\") holds 1 value(s) of 4000 bytes"),
                    HasSubstr("bytes left after its name, datatype and dataspace")));
  // A name without its terminating NUL.
  EXPECT_THAT(refusal([&](std::string& b) { b.at(steps.data_at + 8 + 11) = 'x'; }),
              HasSubstr("name is not NUL-terminated at the end of its declared 12 bytes"));
  // An attribute message version HDF5 1.10 does not know.
  EXPECT_THAT(refusal([&](std::string& b) { b.at(steps.data_at) = 7; }),
              AllOf(HasSubstr("the root group's object header (at byte " + std::to_string(h.start) +
                              ") has attribute message " + std::to_string(index_of(h, steps)) +
                              " of version 7, which HDF5 1.10 does not read (it reads 1 to 3"),
                    HasSubstr("damaged or was written by a newer HDF5")));
  // A datatype class HDF5 does not know.
  EXPECT_THAT(refusal([&](std::string& b) { b.at(type_at) = 0x1e; }),
              HasSubstr("(\"total_steps\")'s datatype holds a type of unknown class 14"));
  // An enum whose base claims 254 bytes in a 1-byte enum: the enum's datatype (8 bytes) is
  // followed by its base's, whose size is its second field.
  const Message& flag = attribute_named(original, h, "flatten_observation");
  const std::uint64_t base_size_at = flag.data_at + 8 + 24 + 8 + 4;
  ASSERT_EQ(field(original, base_size_at, 4), 1u);
  EXPECT_THAT(refusal([&](std::string& b) { set_field(b, base_size_at, 4, 254); }),
              HasSubstr("(\"flatten_observation\")'s datatype holds a 1-byte enum over a "
                        "254-byte base"));
  // Sanity: the unpatched file still loads.
  write_bytes(file, original);
  EXPECT_EQ(load_minari(dir).size(), 5);
}

TEST(Hdf5ObjectHeaderCheck, RefusesAContinuationPastTheFilesEnd) {
  const fs::path dir = minari04("continuation-past-end");
  const fs::path file = main_file(dir);
  const Hdf5Addressing at = addressing_of(file);
  std::string bytes = read_bytes(file);
  const Header h = parse_header(bytes, at, root_address(file, at));
  const Message& m = find_message(h, 0x10);
  set_field(bytes, m.data_at, at.address_bytes, bytes.size() + 100);
  write_bytes(file, bytes);
  EXPECT_THAT(
      check_root(file, at),
      AllOf(HasSubstr("is damaged: continuation message " + std::to_string(index_of(h, m)) +
                      " points to"),
            HasSubstr("at byte " + std::to_string(bytes.size() + 100) + ", past the file's end (" +
                      std::to_string(bytes.size()) + " bytes)")));
}

TEST(Hdf5ObjectHeaderCheck, RefusesAContinuationCycle) {
  // The continuation leads back to the chunk that holds it: a walk that followed it would
  // never end.
  const fs::path dir = minari04("continuation-cycle");
  const fs::path file = main_file(dir);
  const Hdf5Addressing at = addressing_of(file);
  std::string bytes = read_bytes(file);
  const Header h = parse_header(bytes, at, root_address(file, at));
  const Message& m = find_message(h, 0x10);
  set_field(bytes, m.data_at, at.address_bytes, m.chunk_at - at.base);
  write_bytes(file, bytes);
  EXPECT_THAT(check_root(file, at),
              HasSubstr("continuation message " + std::to_string(index_of(h, m)) +
                        " leads back to the header chunk at byte " + std::to_string(m.chunk_at) +
                        " (a cycle)"));
}

TEST(Hdf5ObjectHeaderCheck, RefusesATruncatedObjectHeader) {
  // The file ends inside the root group's first header chunk (HDF5 could not open it; the
  // check itself must not read past the end either).
  const fs::path dir = minari04("truncated");
  const fs::path file = main_file(dir);
  const Hdf5Addressing at = addressing_of(file);
  const std::string bytes = read_bytes(file);
  const Header h = parse_header(bytes, at, root_address(file, at));
  write_bytes(file, bytes.substr(0, h.messages.front().data_at + 4));
  EXPECT_THAT(check_root(file, at),
              AllOf(HasSubstr("is damaged: its header chunk 0"),
                    HasSubstr("runs past the file's end (" +
                              std::to_string(h.messages.front().data_at + 4) + " bytes)")));
  // Cut inside the prefix itself.
  write_bytes(file, bytes.substr(0, h.start + 10));
  EXPECT_THAT(check_root(file, at), HasSubstr("its prefix needs more than its 10 bytes"));
}

TEST(Hdf5ObjectHeaderCheck, RefusesABadVersion2Signature) {
  const fs::path dir = minari04("bad-signature", tracking_order());
  const fs::path file = main_file(dir);
  const Hdf5Addressing at = addressing_of(file);
  std::string bytes = read_bytes(file);
  const Header h = parse_header(bytes, at, root_address(file, at));
  bytes.at(h.start + 3) = 'X';  // "OHDX"
  write_bytes(file, bytes);
  EXPECT_THAT(check_root(file, at),
              HasSubstr("is damaged: it has neither version 1 nor the \"OHDR\" signature of "
                        "version 2"));
}

TEST(Hdf5ObjectHeaderCheck, RefusesDamageInsideTheDenseStore) {
  const fs::path dir = minari04("dense-damage", tracking_order());
  const fs::path file = main_file(dir);
  const Hdf5Addressing at = addressing_of(file);
  const std::string original = read_bytes(file);
  const DenseStore store =
      dense_store(original, at, parse_header(original, at, root_address(file, at)));
  auto refusal = [&](const std::function<void(std::string&)>& patch) {
    std::string bytes = original;
    patch(bytes);
    write_bytes(file, bytes);
    return load_error(dir);
  };
  // The attribute message of action_space in the heap: its name (with its NUL) follows the
  // message's 8-byte header (version 1) or 9-byte header (version 3).
  const std::string name("action_space", 13);
  const std::size_t name_at = original.find(name);
  ASSERT_NE(name_at, std::string::npos);
  const bool version1 = original.at(name_at - 8) == 1 && field(original, name_at - 6, 2) == 13;
  const std::size_t message_at = version1 ? name_at - 8 : name_at - 9;
  ASSERT_EQ(field(original, message_at + 2, 2), 13u) << "not the attribute message";
  EXPECT_THAT(
      refusal([&](std::string& b) { set_field(b, message_at + 6, 2, 2568); }),
      AllOf(HasSubstr("the root group's object header (at byte"),
            HasSubstr("is damaged: densely stored attribute"), HasSubstr("a 2568-byte dataspace")));
  // A name index record whose heap object reaches past its heap block: the record's heap ID
  // (a type byte, a 5-byte offset, a 2-byte length) is its first field. The index is one leaf,
  // whose address follows the header's fixed fields.
  const std::size_t index = store.name_index;
  ASSERT_EQ(original.compare(index, 4, "BTHD"), 0);
  ASSERT_EQ(field(original, index + 12, 2), 0u) << "the name index is not a single leaf";
  const std::uint64_t leaf = at.base + field(original, index + 16, at.address_bytes);
  ASSERT_EQ(original.compare(leaf, 4, "BTLF"), 0);
  EXPECT_THAT(refusal([&](std::string& b) { set_field(b, leaf + 6 + 6, 2, 4000); }),
              HasSubstr("does not lie within the data of its"));
  // A leaf claiming more records than its node holds (the header states the root's count).
  EXPECT_THAT(refusal([&](std::string& b) { set_field(b, index + 16 + at.address_bytes, 2, 60); }),
              HasSubstr("claims 60 records; at most 29 fit its 512 bytes"));
}

TEST(Hdf5ObjectHeaderCheck, FlagsTheEpisodeGroupTheFuzzerFound) {
  // HDF5 1.10.8 read out of bounds (a crash under ASan) looking up an attribute of episode_0:
  // its attribute message 2 states a 2568-byte dataspace in a 48-byte message.
  const Hdf5Addressing at = addressing_of(kRegression);
  H5L_info_t link{};
  {
    const Id f(H5Fopen(kRegression.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
    ASSERT_GE(H5Lget_info(f, "episode_0", &link, H5P_DEFAULT), 0);
  }
  EXPECT_THAT(check_attribute_storage(kRegression, at, link.u.address, "episode_0's object header"),
              AllOf(HasSubstr("episode_0's object header (at byte " +
                              std::to_string(link.u.address) + ") is damaged"),
                    HasSubstr("attribute message 2 claims a 3-byte name"),
                    HasSubstr("a 2568-byte dataspace"), HasSubstr("but holds 48")));
  // Its other groups, and its root, are intact.
  for (const char* name : {"episode_1", "episode_2"}) {
    const Id f(H5Fopen(kRegression.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
    ASSERT_GE(H5Lget_info(f, name, &link, H5P_DEFAULT), 0);
    EXPECT_EQ(check_attribute_storage(kRegression, at, link.u.address, name), "") << name;
  }
  EXPECT_EQ(check_root(kRegression, at), "");
}

// The address of the object header the hard link at `path` ("episode_0/terminations") leads
// to, read from the link as the loader reads it.
std::uint64_t linked_header(const fs::path& file, const std::string& path) {
  const Id f(H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  H5L_info_t link{};
  if (H5Lget_info(f, path.c_str(), &link, H5P_DEFAULT) < 0 || link.type != H5L_TYPE_HARD) {
    throw std::runtime_error("no hard link " + path);
  }
  return link.u.address;
}

// A file's bytes and the header of one of its datasets, parsed before it is patched.
struct Patchable {
  fs::path file;
  Hdf5Addressing at;
  std::string bytes;
  Header header;
  Patchable(const fs::path& dir, const std::string& path)
      : file(main_file(dir)),
        at(addressing_of(file)),
        bytes(read_bytes(file)),
        header(parse_header(bytes, at, linked_header(file, path))) {}
  const Message& message(unsigned type) const { return find_message(header, type); }
  std::string index(unsigned type) const { return std::to_string(index_of(header, message(type))); }
  std::string start() const { return std::to_string(header.start); }
};

constexpr const char* kDatasets[] = {"observations", "actions",     "rewards",
                                     "terminations", "truncations", "infos"};

TEST(Hdf5DatasetHeaderCheck, DatasetsAsHdf5WritesThemPassAndLoad) {
  // Contiguous, chunked (gzip, a fill value, an unlimited first dimension) and compact storage,
  // in HDF5 1.10's default format (version-1 headers, layout version 3) and its latest
  // (version-2 headers, layout version 4 and its chunk indexes), as h5py's libver chooses.
  const std::pair<const char*, Layout> layouts[] = {{"contiguous", Layout::kContiguous},
                                                    {"chunked", Layout::kChunkedGzip},
                                                    {"compact", Layout::kCompact}};
  for (const auto& [label, layout] : layouts) {
    for (const bool latest : {false, true}) {
      Options o;
      o.layout = layout;
      o.latest_format = latest;
      const fs::path dir =
          minari04(std::string("datasets-") + label + (latest ? "-latest" : ""), o);
      SCOPED_TRACE(dir.string());
      const fs::path file = main_file(dir);
      const Hdf5Addressing at = addressing_of(file);
      for (const std::string episode : {"episode_0", "episode_1"}) {
        EXPECT_EQ(check_object_header(file, at, linked_header(file, episode), episode), "");
        for (const char* name : kDatasets) {
          const std::string path = episode + "/" + name;
          EXPECT_EQ(check_object_header(file, at, linked_header(file, path), path), "");
        }
      }
      EXPECT_EQ(load_minari(dir).size(), 5);
    }
  }
}

// A Minari 0.5 dataset folder around the fuzzer's input `file` (kept under kRegressions), with
// the CartPole metadata.json the fuzz target loads it beside.
fs::path fuzzed_dataset(const std::string& name, const std::string& file) {
  const fs::path dir = scratch(name);
  fs::copy_file(kRegressions / file, main_file(dir));
  std::ofstream(dir / "data" / "metadata.json")
      << R"({"total_episodes": null, "total_steps": null, "data_format": "hdf5", )"
         R"("observation_space": "{\"type\": \"Box\", \"dtype\": \"float32\", \"shape\": [4], )"
         R"(\"low\": [-4.8, -Infinity, -0.42, -Infinity], \"high\": [4.8, Infinity, 0.42, )"
         R"(Infinity]}", "action_space": "{\"type\": \"Discrete\", \"dtype\": \"int64\", )"
         R"(\"start\": 0, \"n\": 2}", "env_spec": null, "dataset_id": "fuzz/cartpole-v0"})";
  return dir;
}

TEST(Hdf5DatasetHeaderCheck, TheDatasetTheFuzzerFoundIsRefusedByName) {
  // HDF5 1.10.8 crashed (a SEGV in H5T_copy) opening episode_0/terminations: its datatype is a
  // 6946817-byte enum over a 1-byte integer, and copying the type copies 2 x 6946817 bytes of
  // member values out of the 2 bytes its decoder allocated for them.
  const fs::path dir = fuzzed_dataset("fuzzed-enum", "dataset-enum-larger-than-its-base.hdf5");
  EXPECT_THAT(load_error(dir),
              AllOf(HasSubstr("main_data.hdf5: episode_0/terminations: its object header (at "
                              "byte 12032) is damaged: "),
                    HasSubstr("datatype message 1 holds a 6946817-byte enum over a 1-byte base")));
}

TEST(Hdf5DatasetHeaderCheck, RefusesAnEnumLargerThanItsBase) {
  const fs::path dir = minari04("enum-larger");
  Patchable p(dir, "episode_0/terminations");
  const Message& type = p.message(0x03);
  ASSERT_EQ(field(p.bytes, type.data_at, 1) & 0x0f, 8u) << "not an enum";
  ASSERT_EQ(field(p.bytes, type.data_at + 4, 4), 1u);
  set_field(p.bytes, type.data_at + 4, 4, 6946817);
  write_bytes(p.file, p.bytes);
  EXPECT_THAT(
      load_error(dir),
      AllOf(HasSubstr("main_data.hdf5: episode_0/terminations: its object header (at byte " +
                      p.start() + ") is damaged: datatype message " + p.index(0x03) +
                      " holds a 6946817-byte enum over a 1-byte base")));
}

TEST(Hdf5DatasetHeaderCheck, RefusesACompoundMemberPastTheCompound) {
  // infos: a 16-byte compound of an int32 "lives" at 0 and a double "score" at 8.
  const fs::path dir = minari04("compound-member");
  Patchable p(dir, "episode_1/infos");
  const Message& type = p.message(0x03);
  ASSERT_EQ(field(p.bytes, type.data_at, 1), 0x16u) << "not a version-1 compound";
  const std::uint64_t score = p.bytes.find(std::string("score\0", 6), type.data_at);
  ASSERT_LT(score, type.data_at + type.size);
  ASSERT_EQ(field(p.bytes, score + 8, 4), 8u);  // its offset, after the name padded to 8
  set_field(p.bytes, score + 8, 4, 12);
  write_bytes(p.file, p.bytes);
  EXPECT_EQ(check_object_header(p.file, p.at, p.header.start - p.at.base, "episode_1/infos"),
            "episode_1/infos (at byte " + p.start() + ") is damaged: datatype message " +
                p.index(0x03) +
                " holds a compound member at offset 12 of 8 bytes, past the compound's 16");
}

TEST(Hdf5DatasetHeaderCheck, RefusesContiguousDataPastTheFilesEnd) {
  const fs::path dir = minari04("data-past-end");
  Patchable p(dir, "episode_0/observations");
  const Message& layout = p.message(0x08);
  ASSERT_EQ(field(p.bytes, layout.data_at, 2), 0x0103u) << "not a version-3 contiguous layout";
  const std::uint64_t file_bytes = p.bytes.size();
  set_field(p.bytes, layout.data_at + 2, p.at.address_bytes, file_bytes - 8);
  write_bytes(p.file, p.bytes);
  EXPECT_THAT(load_error(dir),
              HasSubstr("episode_0/observations: its object header (at byte " + p.start() +
                        ") is damaged: layout message " + p.index(0x08) +
                        " places 48 bytes of data at byte " + std::to_string(file_bytes - 8) +
                        ", past the file's end (" + std::to_string(file_bytes) + " bytes)"));
}

TEST(Hdf5DatasetHeaderCheck, RefusesADataspaceOfMoreThan32Dimensions) {
  const fs::path dir = minari04("rank-33");
  Patchable p(dir, "episode_0/actions");
  const Message& space = p.message(0x01);
  ASSERT_EQ(field(p.bytes, space.data_at + 1, 1), 1u);
  set_field(p.bytes, space.data_at + 1, 1, 33);
  write_bytes(p.file, p.bytes);
  EXPECT_THAT(load_error(dir), HasSubstr("episode_0/actions: its object header (at byte " +
                                         p.start() + ") is damaged: dataspace message " +
                                         p.index(0x01) + " is of 33 dimensions (at most 32)"));
}

TEST(Hdf5DatasetHeaderCheck, RefusesStorageThatDisagreesWithTheDataspaceOrDatatype) {
  // Each patch on a fresh file: chunks of another rank than the dataspace's, a fill value of
  // another size than the datatype's, compact data short of the values.
  Options chunked;
  chunked.layout = Layout::kChunkedGzip;
  {
    const fs::path dir = minari04("chunk-rank", chunked);
    Patchable p(dir, "episode_0/observations");
    const Message& layout = p.message(0x08);
    ASSERT_EQ(field(p.bytes, layout.data_at, 3), 0x030203u) << "not a 2-d chunked layout";
    set_field(p.bytes, layout.data_at + 2, 1, 2);
    write_bytes(p.file, p.bytes);
    EXPECT_THAT(load_error(dir),
                HasSubstr("episode_0/observations: its object header (at byte " + p.start() +
                          ") is damaged: layout message " + p.index(0x08) +
                          " gives chunks 1 dimensions; the dataspace has 2"));
  }
  {
    const fs::path dir = minari04("fill-size", chunked);
    Patchable p(dir, "episode_0/rewards");
    const Message& fill = p.message(0x05);
    ASSERT_EQ(field(p.bytes, fill.data_at, 1), 2u);
    ASSERT_EQ(field(p.bytes, fill.data_at + 4, 4), 8u);
    set_field(p.bytes, fill.data_at + 4, 4, 4);
    write_bytes(p.file, p.bytes);
    EXPECT_THAT(load_error(dir),
                HasSubstr("episode_0/rewards: its object header (at byte " + p.start() +
                          ") is damaged: fill value message " + p.index(0x05) +
                          " holds a 4-byte fill value for values of 8 bytes"));
  }
  {
    Options compact;
    compact.layout = Layout::kCompact;
    const fs::path dir = minari04("compact-short", compact);
    Patchable p(dir, "episode_0/actions");
    const Message& layout = p.message(0x08);
    ASSERT_EQ(field(p.bytes, layout.data_at, 4), 0x00100003u) << "not 16 bytes of compact data";
    set_field(p.bytes, layout.data_at + 2, 2, 8);
    write_bytes(p.file, p.bytes);
    EXPECT_THAT(load_error(dir),
                HasSubstr("episode_0/actions: its object header (at byte " + p.start() +
                          ") is damaged: layout message " + p.index(0x08) +
                          " holds 8 bytes of compact data; its 2 values of 8 bytes take 16"));
  }
}

// The root group's symbol table, as HDF5's default format writes it: the B-tree and local heap
// its symbol table message names, and the symbol table node the B-tree's first child is.
struct SymbolTable {
  fs::path dir, file;
  Hdf5Addressing at;
  std::string bytes;
  std::uint64_t btree = 0, heap_data = 0, heap_bytes = 0, first_child = 0;

  explicit SymbolTable(const std::string& name) : dir(minari04(name)), file(main_file(dir)) {
    at = addressing_of(file);
    bytes = read_bytes(file);
    const Header h = parse_header(bytes, at, root_address(file, at));
    const Message& table = find_message(h, 0x11);
    btree = at.base + field(bytes, table.data_at, at.address_bytes);
    const std::uint64_t heap =
        at.base + field(bytes, table.data_at + at.address_bytes, at.address_bytes);
    if (bytes.compare(btree, 4, "TREE") != 0 || bytes.compare(heap, 4, "HEAP") != 0) {
      throw std::runtime_error("the root group's symbol table was not found");
    }
    heap_bytes = field(bytes, heap + 8, at.length_bytes);
    heap_data = at.base + field(bytes, heap + 8 + 2 * at.length_bytes, at.address_bytes);
    first_child = at.base + field(bytes, child_at(0), at.address_bytes);
  }
  std::uint64_t entries_at() const { return btree + 6; }
  // A key, then a child, for each entry.
  std::uint64_t child_at(std::uint64_t i) const {
    return btree + 8 + 2 * at.address_bytes + (i + 1) * at.length_bytes + i * at.address_bytes;
  }
  std::uint64_t name_offset_at(std::uint64_t entry) const {
    return first_child + 8 + entry * (at.length_bytes + at.address_bytes + 24);
  }
  void save() const { write_bytes(file, bytes); }
};

TEST(Hdf5SymbolTableCheck, AnOldStyleRootGroupPassesAndLoads) {
  SymbolTable t("symbol-table-valid");
  EXPECT_EQ(field(t.bytes, t.entries_at(), 2), 1u);
  EXPECT_EQ(t.bytes.compare(t.first_child, 4, "SNOD"), 0);
  EXPECT_EQ(data_detail::check_group_symbol_table(t.file, t.at, root_address(t.file, t.at),
                                                  "the root group"),
            "");
  EXPECT_EQ(load_minari(t.dir).size(), 5);
}

TEST(Hdf5SymbolTableCheck, RefusesABtreeNodeOfMoreEntriesThanANodeHolds) {
  SymbolTable t("symbol-table-entries");
  set_field(t.bytes, t.entries_at(), 2, 33);  // the default group internal node K is 16
  t.save();
  EXPECT_THAT(
      load_error(t.dir),
      HasSubstr("main_data.hdf5: the root group's symbol table is damaged: B-tree node at "
                "byte " +
                std::to_string(t.btree) + " claims 33 entries where a node holds at most 32"));
}

TEST(Hdf5SymbolTableCheck, RefusesAChildPastTheFilesEnd) {
  SymbolTable t("symbol-table-child");
  const std::uint64_t past = t.bytes.size() + 4096;
  set_field(t.bytes, t.child_at(0), t.at.address_bytes, past - t.at.base);
  t.save();
  EXPECT_THAT(load_error(t.dir),
              HasSubstr("the root group's symbol table is damaged: B-tree node at byte " +
                        std::to_string(t.btree) + "'s child 0 is at byte " + std::to_string(past) +
                        ", past the end of the file"));
}

TEST(Hdf5SymbolTableCheck, RefusesASymbolTableNodeWithoutItsSignature) {
  SymbolTable t("symbol-table-signature");
  t.bytes.replace(t.first_child, 4, "SNOX");
  t.save();
  EXPECT_THAT(load_error(t.dir),
              HasSubstr("the root group's symbol table is damaged: symbol table node at byte " +
                        std::to_string(t.first_child) + " has signature \"SNOX\", not \"SNOD\""));
}

TEST(Hdf5SymbolTableCheck, RefusesANameOffsetPastTheLocalHeap) {
  SymbolTable t("symbol-table-name");
  const std::uint64_t offset = t.heap_bytes + 8;
  set_field(t.bytes, t.name_offset_at(1), t.at.length_bytes, offset);
  t.save();
  EXPECT_THAT(load_error(t.dir),
              HasSubstr("the root group's symbol table is damaged: symbol table node at byte " +
                        std::to_string(t.first_child) + "'s entry 1 names a link by offset " +
                        std::to_string(offset) + " into the local heap, past its " +
                        std::to_string(t.heap_bytes) + "-byte data segment"));
}

TEST(Hdf5SymbolTableCheck, TheRootGroupTheFuzzerFoundIsRefusedByName) {
  // HDF5 1.10.8 crashed (a SEGV in H5F__accum_read under H5G__node_sumup) counting the root
  // group's links: its B-tree node's left sibling is overwritten with bytes of a superblock,
  // an address far past the file's end.
  const fs::path dir =
      fuzzed_dataset("fuzzed-symbol-table", "root-symbol-table-sibling-past-the-files-end.hdf5");
  EXPECT_THAT(load_error(dir),
              HasSubstr("main_data.hdf5: the root group's symbol table is damaged: B-tree node "
                        "at byte 136's left sibling is at byte "));
}

}  // namespace
}  // namespace gladius
