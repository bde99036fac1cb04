#include "bodyslam/models/checkpoint/state_dict_reader.h"

#include <caffe2/serialize/inline_container.h>
#include <caffe2/serialize/istream_adapter.h>
#include <torch/torch.h>

#include <fstream>
#include <random>
#include <sstream>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "support/test_support.h"

namespace bodyslam::checkpoint {
namespace {

namespace fs = std::filesystem;

struct ManifestEntry {
  std::string key;
  std::vector<int64_t> shape;
  std::string dtype;
};

// manifest.txt: `key<TAB>[d0,d1,...]<TAB>dtype` per line.
std::vector<ManifestEntry> ReadManifest(const fs::path& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  std::vector<ManifestEntry> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::istringstream fields(line);
    ManifestEntry e;
    std::string shape;
    std::getline(fields, e.key, '\t');
    std::getline(fields, shape, '\t');
    std::getline(fields, e.dtype, '\t');
    shape = shape.substr(1, shape.size() - 2);
    std::istringstream dims(shape);
    std::string d;
    while (std::getline(dims, d, ',')) e.shape.push_back(std::stoll(d));
    out.push_back(e);
  }
  return out;
}

std::string DtypeName(const at::Tensor& t) {
  switch (t.scalar_type()) {
    case at::kFloat:
      return "float32";
    case at::kLong:
      return "int64";
    case at::kDouble:
      return "float64";
    case at::kInt:
      return "int32";
    default:
      return std::string(c10::toString(t.scalar_type()));
  }
}

std::vector<fs::path> TinyCheckpoints(const fs::path& shared) {
  std::vector<fs::path> out;
  for (const char* name : {"tiny_ZoeD_N", "tiny_ZoeD_K", "tiny_ZoeD_NK"}) {
    out.push_back(shared / "fixtures/zoe" / name / (std::string(name) + ".pt"));
  }
  return out;
}

// Expects `fn` to throw bodyslam::Error whose message names `file` and contains `what`.
template <typename Fn>
void ExpectErrorNaming(Fn fn, const fs::path& file, const std::string& what) {
  try {
    fn();
    ADD_FAILURE() << "no error for " << file;
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(file.string()), std::string::npos) << msg;
    EXPECT_NE(msg.find(what), std::string::npos) << msg;
  }
}

TEST(StateDictReader, ReadsEveryTinyZoeCheckpointAsItsManifestSays) {
  BODYSLAM_REQUIRE_SHARED(shared);
  for (const auto& pt : TinyCheckpoints(shared)) {
    SCOPED_TRACE(pt.string());
    const auto manifest = ReadManifest(pt.parent_path() / "manifest.txt");
    const NamedTensors dict = ReadStateDict(pt);
    ASSERT_EQ(dict.size(), manifest.size());
    for (size_t i = 0; i < dict.size(); ++i) {
      EXPECT_EQ(dict[i].first, manifest[i].key) << "entry " << i;
      EXPECT_EQ(dict[i].second.sizes().vec(), manifest[i].shape) << manifest[i].key;
      EXPECT_EQ(DtypeName(dict[i].second), manifest[i].dtype) << manifest[i].key;
    }
    // Values that are known without the generator: the log-binomial index buffers.
    for (const auto& [key, t] : dict) {
      if (key.find("log_binomial_transform.k_idx") != std::string::npos) {
        EXPECT_TRUE(torch::equal(t.flatten(), torch::arange(t.numel(), torch::kLong))) << key;
      }
      if (key.find("log_binomial_transform.K_minus_1") != std::string::npos) {
        EXPECT_EQ(t.item<float>(), 63.0f) << key;
      }
    }
  }
}

TEST(StateDictReader, ListsTopLevelKeysOfTheTrainerFormat) {
  BODYSLAM_REQUIRE_SHARED(shared);
  const auto pt = TinyCheckpoints(shared)[0];
  EXPECT_EQ(ReadTopLevelKeys(pt), (std::vector<std::string>{"model", "optimizer", "epoch"}));
  // 'optimizer' is None: asking for it as a state dict is an error naming the file.
  ExpectErrorNaming([&] { ReadStateDict(pt, "optimizer"); }, pt, "not a state dict");
  ExpectErrorNaming([&] { ReadStateDict(pt, "weights"); }, pt, "no 'weights' entry");
}

TEST(StateDictReader, RoundTripsWhatLibTorchPickles) {
  // torch::pickle_save writes the same zip + pickle format as Python's torch.save (prefix
  // `archive/`, a plain dict instead of an OrderedDict); the values must come back exactly,
  // including views with strides and storage offsets.
  torch::manual_seed(3);
  const auto base = torch::randn({4, 5});
  c10::Dict<std::string, at::Tensor> dict;
  dict.insert("a.weight", base);
  dict.insert("a.transposed", base.t());
  dict.insert("b.slice", base.narrow(0, 1, 2));
  dict.insert("c.index", torch::arange(7, torch::kLong));
  dict.insert("d.scalar", torch::tensor(2.5, torch::kDouble));
  const std::vector<char> bytes = torch::pickle_save(c10::IValue(dict));
  const fs::path file = testing::TempDir("pickle") / "saved.pt";
  WriteFileAtomic(file, std::string(bytes.begin(), bytes.end()));

  const NamedTensors read = ReadStateDict(file, "");
  ASSERT_EQ(read.size(), 5u);
  std::map<std::string, at::Tensor> by_name(read.begin(), read.end());
  for (const auto& entry : dict) {
    ASSERT_TRUE(by_name.count(entry.key())) << entry.key();
    const auto& got = by_name.at(entry.key());
    EXPECT_EQ(got.sizes(), entry.value().sizes()) << entry.key();
    EXPECT_EQ(got.scalar_type(), entry.value().scalar_type()) << entry.key();
    EXPECT_TRUE(torch::equal(got, entry.value())) << entry.key();
  }
}

TEST(StateDictReader, TruncatedFilesGiveClearErrors) {
  BODYSLAM_REQUIRE_SHARED(shared);
  const auto pt = TinyCheckpoints(shared)[1];
  const std::string bytes = ReadFileToString(pt);
  const fs::path dir = testing::TempDir("truncated");
  for (const size_t keep :
       {bytes.size() - 1, bytes.size() / 2, size_t{100}, size_t{3}, size_t{0}}) {
    SCOPED_TRACE(keep);
    const fs::path file = dir / ("cut_" + std::to_string(keep) + ".pt");
    WriteFileAtomic(file, bytes.substr(0, keep));
    ExpectErrorNaming([&] { ReadStateDict(file); }, file, "");
  }
}

TEST(StateDictReader, ForeignFilesGiveClearErrors) {
  const fs::path dir = testing::TempDir("foreign");
  std::mt19937 rng(7);
  std::string noise(100000, '\0');
  for (auto& c : noise) c = static_cast<char>(rng() & 0xff);
  const fs::path random_file = dir / "random.pt";
  WriteFileAtomic(random_file, noise);
  ExpectErrorNaming([&] { ReadStateDict(random_file); }, random_file, "not a readable PyTorch zip");

  const fs::path text_file = dir / "text.pt";
  WriteFileAtomic(text_file, "this is not a checkpoint\n");
  ExpectErrorNaming([&] { ReadStateDict(text_file); }, text_file, "not a readable PyTorch zip");

  const fs::path missing = dir / "missing.pt";
  ExpectErrorNaming([&] { ReadStateDict(missing); }, missing, "no such checkpoint file");

  // A zip archive that is a torch archive but not of a dict: a pickled list.
  const std::vector<char> list_bytes = torch::pickle_save(c10::IValue(c10::List<int64_t>({1, 2})));
  const fs::path list_file = dir / "list.pt";
  WriteFileAtomic(list_file, std::string(list_bytes.begin(), list_bytes.end()));
  ExpectErrorNaming([&] { ReadStateDict(list_file); }, list_file, "not a dict");

  // torch::save (C++) writes a TorchScript module archive, not the torch.save format: its
  // data.pkl holds a module object, which is refused by name rather than misread.
  const fs::path script_file = dir / "torch_save.pt";
  torch::save(torch::ones({2}), script_file.string());
  ExpectErrorNaming([&] { ReadStateDict(script_file); }, script_file, "not a dict");
}

TEST(StateDictReader, CorruptPickleOrStorageGivesClearErrors) {
  // Rewrite one stored record of a valid archive with torch's own writer, then read it back.
  torch::manual_seed(5);
  c10::Dict<std::string, at::Tensor> dict;
  dict.insert("w", torch::randn({3, 3}));
  const std::vector<char> good = torch::pickle_save(c10::IValue(dict));
  std::istringstream good_stream(std::string(good.begin(), good.end()));
  caffe2::serialize::PyTorchStreamReader reader(&good_stream);
  const fs::path dir = testing::TempDir("corrupt");

  auto write_archive = [&](const fs::path& file, const std::string& pickle, bool drop_storage,
                           size_t storage_bytes) {
    caffe2::serialize::PyTorchStreamWriter writer(file.string());
    writer.writeRecord("data.pkl", pickle.data(), pickle.size());
    if (!drop_storage) {
      auto [data, size] = reader.getRecord("data/0");
      writer.writeRecord("data/0", data.get(), std::min(size, storage_bytes));
    }
    writer.writeEndOfFile();
  };
  auto [pkl, pkl_size] = reader.getRecord("data.pkl");
  const std::string pickle(static_cast<const char*>(pkl.get()), pkl_size);

  const fs::path no_storage = dir / "no_storage.pt";
  write_archive(no_storage, pickle, true, 0);
  ExpectErrorNaming([&] { ReadStateDict(no_storage, ""); }, no_storage, "data/0 is missing");

  const fs::path short_storage = dir / "short_storage.pt";
  write_archive(short_storage, pickle, false, 8);
  ExpectErrorNaming([&] { ReadStateDict(short_storage, ""); }, short_storage, "holds 8 bytes");

  const fs::path cut_pickle = dir / "cut_pickle.pt";
  write_archive(cut_pickle, pickle.substr(0, pickle.size() / 2), false, 1 << 20);
  ExpectErrorNaming([&] { ReadStateDict(cut_pickle, ""); }, cut_pickle, "truncated");

  std::string bad_op = pickle;
  bad_op[2] = '\xff';  // right after PROTO 2: an opcode that does not exist
  const fs::path bad_opcode = dir / "bad_opcode.pt";
  write_archive(bad_opcode, bad_op, false, 1 << 20);
  ExpectErrorNaming([&] { ReadStateDict(bad_opcode, ""); }, bad_opcode,
                    "unsupported pickle opcode 0xff");
}

}  // namespace
}  // namespace bodyslam::checkpoint
