// Crafted-file regression tests for the parsers of outside files (issue #14, findings 1–5, 7–10): each
// builds the hostile input that broke the parser — a crash, a hang, gigabytes from a small file — and checks
// that it now fails with a one-line ha2g::Error (or is read correctly) within bounded time and memory.
// Also built with -DHA2G_SANITIZE=ON against the sanitized parser library (ASan + UBSan).
#include <torch/torch.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "bounded.h"
#include "builders.h"
#include "common/atomic_file.h"
#include "common/error.h"
#include "convert/published.h"
#include "data/lmdb_check.h"
#include "data/manifest.h"
#include "data/store.h"
#include "data/verify.h"
#include "io/npy.h"
#include "io/pickle.h"
#include "io/safetensors.h"
#include "io/zip_reader.h"
#include "model/config.h"
#include "model/model_size.h"
#include "small_dataset.h"
#include "testing.h"
#include "text/words.h"

using namespace ha2g;
namespace fs = std::filesystem;
namespace pk = ha2g::pickle;
using craft::Pickle;
using test::run_bounded;
using test::starts_with;

namespace {

pk::Options popts() {
  pk::Options o;
  o.source = "test.pkl";
  o.object_classes = {"argparse.Namespace"};
  o.load_storage = [](const pk::StorageRequest& rq) { return torch::zeros({rq.numel}, torch::TensorOptions().dtype(rq.dtype)); };
  return o;
}

void write(const std::string& path, const std::string& bytes) {
  std::ofstream o(path, std::ios::binary | std::ios::trunc);
  o.write(bytes.data(), std::streamsize(bytes.size()));
}

std::string slurp(const std::string& path) { return read_file(path); }

std::string random_bytes(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::string s(n, '\0');
  for (auto& c : s) c = char(rng());
  return s;
}

#define EXPECT_ERROR_HAS(result, needle)                                                 \
  do {                                                                                   \
    const std::string r_ = (result);                                                     \
    EXPECT_TRUE(starts_with(r_, "error: ")) << r_;                                       \
    EXPECT_NE(r_.find(needle), std::string::npos) << "expected '" << (needle) << "' in: " << r_; \
  } while (0)

double seconds_of(const std::function<void()>& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

// ---- finding 1: pickle blow-ups within the limits -------------------------------------------------------

// t_k = (t_{k-1}, t_{k-1}) as a dict key: the key signature used to be built by expanding the tree (2^40
// leaves from a 300-byte pickle: a hang, gigabytes). Now keys are hash-consed: linear.
TEST(PickleBudget, DoublingTupleDictKeyIsLinear) {
  Pickle p;
  craft::doubling_tuple(p, 40);
  p.op('}').get(40).str("v").op('s');
  const std::string data = p.done();
  EXPECT_LT(data.size(), 400u);
  std::string r = run_bounded([&] {
    pk::Tree t = pk::unpickle(data, popts());
    require(t.root().is(pk::Type::Dict) && t.root().entries.size() == 1, "test", "one entry expected");
  }, uint64_t(512) << 20, 20);
  EXPECT_EQ(r, "ok");
}

// Hash-consing keeps Python's key equality: (1, 1), (1.0, True) and a memoised (1, 1) are one key.
TEST(PickleBudget, TupleKeysKeepPythonEquality) {
  Pickle p;
  p.op('}').mark();
  p.i(1).i(1).op('\x86').put(0).str("a");
  p.f(1.0).op('\x88').op('\x86').str("b");
  p.get(0).str("c");
  p.i(1).i(2).op('\x86').str("d");
  p.op('u');
  pk::Tree t = pk::unpickle(p.done(), popts());
  ASSERT_EQ(t.root().entries.size(), 2u);
  EXPECT_EQ(t.root().entries[0].second->s, "c");
  EXPECT_EQ(t.root().entries[1].second->s, "d");
}

// The same tuple converted to JSON (`ha2g import --info` prints args): output is bounded.
TEST(PickleBudget, DoublingTupleToJsonIsBounded) {
  Pickle p;
  craft::doubling_tuple(p, 40);
  p.op(']').get(40).op('a');
  const std::string data = p.done();
  std::string r = run_bounded([&] {
    pk::Tree t = pk::unpickle(data, popts());
    (void)pk::to_json(t.root());
  }, uint64_t(512) << 20, 20);
  EXPECT_ERROR_HAS(r, "bytes of JSON");
}

// `ha2g import --info` on a 400-byte checkpoint whose args Namespace holds that tuple.
TEST(PickleBudget, CheckpointArgsBombIsBounded) {
  Pickle bomb;
  craft::doubling_tuple(bomb, 40);
  const std::string extra = bomb.b.substr(2) + Pickle().str("bomb").b.substr(2) + Pickle().get(40).b.substr(2);
  const std::string dir = test::temp_dir("args_bomb");
  write(dir + "/c.bin", craft::published_checkpoint(6, extra));
  std::string r = run_bounded([&] { (void)convert::read_published_checkpoint(dir + "/c.bin", false); }, uint64_t(512) << 20, 20);
  EXPECT_ERROR_HAS(r, "bytes of JSON");
  fs::remove_all(dir);
}

// One memoised 1 MiB string re-encoded a thousand times (6 bytes per copy): charged to the work budget.
TEST(PickleBudget, RepeatedCodecsEncodeIsBudgeted) {
  Pickle p;
  p.glob("_codecs", "encode").put(1).str(std::string(1 << 20, 'x')).str("latin1").op('\x86').put(2).op('0').op('0');
  for (int k = 0; k < 1000; ++k) p.get(1).get(2).op('R').op('0');
  p.op('N');
  const std::string data = p.done();
  std::string r = run_bounded([&] { (void)pk::unpickle(data, popts()); }, uint64_t(768) << 20, 30);
  EXPECT_ERROR_HAS(r, "budget");
}

// numpy _reconstruct + BUILD with the same memoised 1 MiB of bytes, again and again.
TEST(PickleBudget, RepeatedNumpyBuildIsBudgeted) {
  Pickle p;
  p.glob("numpy.core.multiarray", "_reconstruct").put(1).op('0');
  p.glob("numpy", "ndarray").i(0).op('\x85').bytes("b").op('\x87').put(3).op('0');
  p.glob("numpy", "dtype").str("u1").op('\x89').op('\x88').op('\x87').op('R').put(4).op('0');
  p.mark().i(1).i(1 << 20).op('\x85').get(4).op('\x89').bytes(std::string(1 << 20, '\1')).tuple().put(5).op('0');
  for (int k = 0; k < 1000; ++k) p.get(1).get(3).op('R').get(5).op('b').op('0');
  p.op('N');
  const std::string data = p.done();
  std::string r = run_bounded([&] { (void)pk::unpickle(data, popts()); }, uint64_t(768) << 20, 30);
  EXPECT_ERROR_HAS(r, "budget");
}

// ---- finding 2: ZIP and storage allocation -------------------------------------------------------------

// Two deflated entries promising 1000 MiB each from 1 MiB of data (ratio 1000, under the per-entry 1100):
// 2 GB from a 2 MB file. The total is now bounded by the archive's size.
TEST(ZipBudget, TotalDeclaredSizeIsBounded) {
  using craft::RawEntry;
  const uint64_t big = uint64_t(1000) << 20;
  const std::string z = craft::raw_zip({RawEntry{"a", 8, random_bytes(1 << 20, 1), big}, RawEntry{"b", 8, random_bytes(1 << 20, 2), big}});
  try {
    ZipReader::from_memory(z, "bomb.zip");
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("more than this"), std::string::npos) << e.what();
  }
}

// A storage entry declaring 900 MiB (within every limit) whose deflate data is garbage: memory used to be
// allocated at the declared size before decompressing; now it grows as bytes really arrive.
TEST(ZipBudget, StorageMemoryGrowsWithItsData) {
  using craft::RawEntry;
  const int64_t numel = int64_t(900) << 18;  // float32: 900 MiB
  Pickle p;
  p.glob("collections", "OrderedDict").op(')').op('R').mark().str("w");
  craft::tensor(p, "0", numel, 0, {numel}, {1});
  p.op('u');
  const std::string pkl = p.done();
  const std::string z = craft::raw_zip({RawEntry{"archive/data.pkl", 0, pkl}, RawEntry{"archive/data/0", 8, random_bytes(1 << 20, 3), uint64_t(numel) * 4}});
  const std::string dir = test::temp_dir("zip_grow");
  write(dir + "/c.zip", z);
  std::string r = run_bounded([&] { (void)pk::load_torch_checkpoint(dir + "/c.zip"); }, uint64_t(512) << 20, 60);
  EXPECT_ERROR_HAS(r, "ZIP entry");
  fs::remove_all(dir);
}

// Entry b's local header lies inside entry a's data (the overlapping-files bomb technique).
TEST(ZipLayout, OverlappingEntriesAreRefused) {
  using craft::RawEntry;
  std::string inner = craft::raw_zip({RawEntry{"b", 0, "BBBB"}});
  inner.resize(30 + 1 + 4);
  const std::string z = craft::raw_zip({RawEntry{"a", 0, inner}, RawEntry{"b", 0, "BBBB", 0, 0, 31}});
  const std::string dir = test::temp_dir("zip_overlap");
  write(dir + "/o.zip", z);
  for (int from_file = 0; from_file < 2; ++from_file) {
    try {
      if (from_file) ZipReader::open(dir + "/o.zip");
      else ZipReader::from_memory(z, "o.zip");
      ADD_FAILURE() << "accepted (from_file " << from_file << ")";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("overlapping"), std::string::npos) << e.what();
    }
  }
  fs::remove_all(dir);
}

TEST(ZipLayout, OutOfOrderEntriesAreRefused) {
  using craft::RawEntry;
  const std::string z = craft::raw_zip({RawEntry{"a", 0, "AAAA"}, RawEntry{"b", 0, "BB"}}, {1, 0});
  try {
    ZipReader::from_memory(z, "r.zip");
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("out-of-order"), std::string::npos) << e.what();
  }
  // The same entries in order are a valid archive.
  ZipReader ok = ZipReader::from_memory(craft::raw_zip({RawEntry{"a", 0, "AAAA"}, RawEntry{"b", 0, "BB"}}), "ok.zip");
  EXPECT_EQ(ok.read("a"), "AAAA");
}

TEST(ZipLayout, ArchivesOfLibzipStillLoad) {
  const std::string z = craft::make_zip({{"x/data.pkl", "p"}, {"x/a", std::string(5000, 'a')}}, true);
  ZipReader r = ZipReader::from_memory(z, "ok.zip");
  EXPECT_EQ(r.read("x/a"), std::string(5000, 'a'));
  const std::string dir = test::temp_dir("zip_ok");
  write(dir + "/ok.zip", z);
  EXPECT_EQ(ZipReader::open(dir + "/ok.zip").read("x/data.pkl"), "p");
  fs::remove_all(dir);
}

// Found by fuzz_zip_file (scripts/fuzz_long.sh, UBSan): an entry read into growing memory computed
// `nullptr + offset` on every chunk after the first — undefined behaviour for any entry over 64 KiB or any
// short read of libzip. Only the ASan + UBSan build (-DHA2G_SANITIZE=ON) sees it fail before the fix.
TEST(ZipLayout, EntriesReadInManyChunksAreWhole) {
  std::string big(200 << 10, '\0');
  for (size_t i = 0; i < big.size(); ++i) big[i] = char((i * 7919) >> 5);
  const std::string dir = test::temp_dir("zip_chunks");
  for (int deflate = 0; deflate < 2; ++deflate) {
    write(dir + "/c.zip", craft::make_zip({{"x/big", big}, {"x/small", "s"}}, deflate != 0));
    ZipReader z = ZipReader::open(dir + "/c.zip");
    EXPECT_EQ(z.read("x/big"), big) << "deflate " << deflate;
    EXPECT_EQ(z.read("x/small"), "s");
  }
  fs::remove_all(dir);
}

// ---- finding 3: sizes from one integer --------------------------------------------------------------------

// A Vocab claiming 2^26 words with none listed: published.cpp built a 2^26-string table (2 GB).
TEST(ModelSize, VocabularySizeMustBeBackedByTheFile) {
  const std::string dir = test::temp_dir("vocab_liar");
  write(dir + "/c.bin", craft::published_checkpoint(int64_t(1) << 26));
  std::string r = run_bounded([&] { (void)convert::read_published_checkpoint(dir + "/c.bin", false); }, uint64_t(1) << 30, 30);
  EXPECT_ERROR_HAS(r, "lists only");
  // A vocabulary that lists its words is read as before.
  write(dir + "/ok.bin", craft::published_checkpoint(10));
  auto ck = convert::read_published_checkpoint(dir + "/ok.bin", true);
  EXPECT_EQ(ck.lang.n_words, 10);
  EXPECT_EQ(ck.lang.index2word.size(), 10u);
  fs::remove_all(dir);
}

TEST(ModelSize, ConfigIsSizedBeforeBuilding) {
  ModelConfig c;
  c.n_words = 50000000;
  c.wordembed_dim = 4096;
  try {
    check_model_size(c, "cfg");
    ADD_FAILURE() << "a 5e7 x 4096 x 7 embedding config was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("more than the limit"), std::string::npos) << e.what();
  }
  // The published TED-Expressive model (26k words) is far below the bound, and the bound is not loose by
  // more than the fixed allowance: hidden 300 / 4 layers / 6 levels ≈ 90 M values.
  ModelConfig ted;
  ted.n_words = 26000;
  ted.n_speakers = 1400;
  EXPECT_NO_THROW(check_model_size(ted, "ted"));
  const uint64_t n = model_value_bound(ted);
  EXPECT_GT(n, uint64_t(50e6));
  EXPECT_LT(n, uint64_t(200e6));
  // A file cannot fill a model larger than itself.
  EXPECT_THROW(check_model_size(ted, "file", 1000), Error);
  EXPECT_NO_THROW(check_model_size(ted, "file", int64_t(n)));
}

// ---- finding 4: quadratic alias scan ----------------------------------------------------------------------

// 150 000 distinct views of one storage: the alias scan compared every pair (1.1e10 comparisons, about a
// minute). Each view costs the unpickler ~1 kB, within its budget.
TEST(Published, ManyViewsOfOneStorageAreLinear) {
  const int n = 150000;
  Pickle p;
  p.op('}').mark().str("gen_dict_1").glob("collections", "OrderedDict").op(')').op('R').mark();
  p.glob("torch._utils", "_rebuild_tensor_v2").put(0).op('0');
  p.mark().str("storage").glob("torch", "FloatStorage").str("0").str("cpu").i(n + 1).tuple().op('Q').put(1).op('0');
  p.glob("collections", "OrderedDict").op(')').op('R').put(2).op('0');
  p.i(1).op('\x85').put(3).op('0').op('\x89').put(4).op('0');
  auto view = [&](int64_t offset) { p.get(0).mark().get(1).i(offset).get(3).get(3).get(4).get(2).tuple().op('R'); };
  for (int k = 0; k < n; ++k) {
    p.str("t" + std::to_string(k));
    view(k);
  }
  p.str("again");  // an exact repeat of a view is still found as an alias
  view(7);
  p.op('u').op('u');
  const std::string dir = test::temp_dir("views");
  write(dir + "/c.bin", craft::torch_zip(p.done(), {{"0", std::string(size_t(n + 1) * 4, '\0')}}));
  std::string r = run_bounded([&] {
    double s = seconds_of([&] {
      auto ck = convert::read_published_checkpoint(dir + "/c.bin", false);
      require(ck.aliases.size() == 1 && ck.aliases.at("gen_dict_1.again") == "gen_dict_1.t7", "test", "alias not found");
    });
    require(s < 30, "test", "took " + std::to_string(s) + " s");
  }, uint64_t(3) << 30, 90);
  EXPECT_EQ(r, "ok");
  fs::remove_all(dir);
}

// ---- finding 5: YAML aliases and depth ----------------------------------------------------------------------

TEST(YamlConfig, SelfContainingAnchorIsRefused) {
  std::string r = run_bounded([] { (void)parse_model_config("mean_pose: &a [0.0, *a]\n", "x.yml"); }, uint64_t(1) << 30, 20);
  EXPECT_ERROR_HAS(r, "aliases");
}

TEST(YamlConfig, BillionLaughsIsRefused) {
  std::string y = "l0: &l0 [1, 1, 1, 1, 1, 1, 1, 1, 1]\n";
  for (int k = 1; k <= 9; ++k) {
    std::string a = "*l" + std::to_string(k - 1);
    y += "l" + std::to_string(k) + ": &l" + std::to_string(k) + " [" + a + ", " + a + ", " + a + ", " + a + ", " + a +
         ", " + a + ", " + a + ", " + a + ", " + a + "]\n";
  }
  y += "mean_pose: *l9\n";
  std::string r = run_bounded([&] { (void)parse_model_config(y, "laughs.yml"); }, uint64_t(1) << 30, 20);
  EXPECT_ERROR_HAS(r, "aliases");
}

TEST(YamlConfig, DeepNestingIsRefused) {
  const std::string y = "mean_pose: " + std::string(100, '[') + "1" + std::string(100, ']') + "\n";
  std::string r = run_bounded([&] { (void)parse_model_config(y, "deep.yml"); }, uint64_t(1) << 30, 20);
  EXPECT_ERROR_HAS(r, "nested deeper");
  // An anchor that nothing refers to is harmless and accepted; so is an override value.
  EXPECT_EQ(parse_model_config("hidden_size: &h 64\n", "a.yml").hidden_size, 64);
  ModelConfig c;
  apply_config_override(c, "n_layers=3");
  EXPECT_EQ(c.n_layers, 3);
  EXPECT_THROW(apply_config_override(c, "mean_pose=*a"), Error);
}

// Found by fuzz_config (scripts/fuzz_long.sh): after a leading ',' yaml-cpp's event parser reports empty
// documents forever, and the alias guard walked to the last document: `--set 'hidden_size=, 2]28'` (or a
// config file starting with ',') hung. Configs are one document, read as YAML::Load reads them.
TEST(YamlConfig, LeadingFlowIndicatorDoesNotHang) {
  for (const std::string v : {", 2]28", ","}) {
    std::string r = run_bounded([&] { ModelConfig c; apply_config_override(c, "hidden_size=" + v, "--set"); }, uint64_t(1) << 30, 20);
    EXPECT_TRUE(starts_with(r, "error: ")) << "'" << v << "': " << r;
    r = run_bounded([&] { (void)parse_model_config(v + "\n", "x.yml"); }, uint64_t(1) << 30, 20);
    EXPECT_NE(r, "timeout") << v;
    EXPECT_EQ(r.rfind("signal", 0), std::string::npos) << r;
  }
  // A second document is not read (as before the guard): its alias is never expanded.
  EXPECT_EQ(parse_model_config("hidden_size: 64\n---\nmean_pose: *a\n", "two.yml").hidden_size, 64);
}

// Found by fuzz_config: a string value that is not UTF-8 (`name: "\xe9"`) was accepted, and writing the
// config back (config.yml of a run, a model file's metadata) threw an uncaught JSON exception.
// Found by fuzz_config: a key that is a list threw yaml-cpp's own exception, which ended `ha2g train`.
TEST(YamlConfig, KeyThatIsAListIsAnError) {
  EXPECT_THROW(parse_model_config("{[]}", "k.yml"), Error);
  EXPECT_THROW(parse_model_config("? [a, b]\n: 3\n", "k.yml"), Error);
}

TEST(YamlConfig, StringsMustBeUtf8) {
  std::string r = run_bounded([] { (void)config_to_yaml(parse_model_config("name: t\xe9\xe9\n", "u.yml")); }, uint64_t(1) << 30, 20);
  EXPECT_ERROR_HAS(r, "UTF-8");
  r = run_bounded([] { ModelConfig c; apply_config_override(c, "name=\xff", "--set"); (void)config_to_json(c).dump(); }, uint64_t(1) << 30, 20);
  EXPECT_ERROR_HAS(r, "UTF-8");
  EXPECT_EQ(parse_model_config("name: \xc3\xa9t\xc3\xa9\n", "ok.yml").name, "\xc3\xa9t\xc3\xa9");
}

// ---- finding 7: overlap checks and zero-size dimensions -----------------------------------------------------

namespace {
std::string safetensors_with_header(const std::string& header, size_t data) {
  std::string out(8, '\0');
  for (int i = 0; i < 8; ++i) out[size_t(i)] = char((header.size() >> (8 * i)) & 0xff);
  return out + header + std::string(data, '\0');
}
}  // namespace

// An empty tensor sorted between two overlapping ones hid the overlap (only neighbours were compared).
TEST(Safetensors, OverlapBehindAnEmptyTensorIsFound) {
  const std::string h =
      R"({"a": {"dtype": "U8", "shape": [100], "data_offsets": [0, 100]},)"
      R"( "e": {"dtype": "U8", "shape": [0], "data_offsets": [0, 0]},)"
      R"( "c": {"dtype": "U8", "shape": [10], "data_offsets": [50, 60]}})";
  try {
    parse_safetensors(safetensors_with_header(h, 100), "x");
    ADD_FAILURE() << "overlap accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("overlap"), std::string::npos) << e.what();
  }
}

// [0, 2^62, 4]: a zero dimension switched off the size checks of the others (LibTorch then multiplies them).
TEST(Safetensors, ZeroDimensionDoesNotDisableTheSizeChecks) {
  const std::string h = R"({"z": {"dtype": "F32", "shape": [0, 4611686018427387904, 4], "data_offsets": [0, 0]}})";
  EXPECT_THROW(parse_safetensors(safetensors_with_header(h, 0), "x"), Error);
  const std::string ok = R"({"z": {"dtype": "F32", "shape": [0, 3], "data_offsets": [0, 0]}})";
  EXPECT_EQ(parse_safetensors(safetensors_with_header(ok, 0), "x").at("z").sizes().vec(), (std::vector<int64_t>{0, 3}));
}

TEST(Npy, ZeroDimensionDoesNotDisableTheSizeChecks) {
  std::string h = "{'descr': '<f4', 'fortran_order': False, 'shape': (0, 999999999999999, 999999999999999), }";
  while ((10 + h.size() + 1) % 64) h.push_back(' ');
  h.push_back('\n');
  std::string f = std::string("\x93NUMPY\x01\x00", 8) + char(h.size() & 0xff) + char(h.size() >> 8) + h;
  EXPECT_THROW(parse_npy(f, "x.npy"), Error);
}

TEST(PickleBudget, ZeroDimensionTensorViewIsBounded) {
  const int64_t huge = int64_t(1) << 62;
  Pickle p;
  craft::tensor(p, "0", 4, 0, {0, huge, huge}, {1, 1, 1});
  EXPECT_THROW(pk::unpickle(p.done(), popts()), Error);
  Pickle q;  // the numpy array path
  q.glob("numpy.core.multiarray", "_reconstruct").glob("numpy", "ndarray").i(0).op('\x85').bytes("b").op('\x87').op('R');
  q.mark().i(1).mark().i(0).i(huge).i(huge).tuple().glob("numpy", "dtype").str("f4").op('\x89').op('\x88').op('\x87').op('R');
  q.op('\x89').bytes("").tuple().op('b');
  EXPECT_THROW(pk::unpickle(q.done(), popts()), Error);
}

// ---- finding 8: LMDB files from strangers -------------------------------------------------------------------

namespace {
struct SmallDataset {
  std::string root, dir, mdb;
  SmallDataset(const std::string& tag) {
    root = test::temp_dir(tag);
    dir = root + "/ds";
    craft::write_small_dataset(dir, 3);
    mdb = dir + "/data.mdb";
  }
  ~SmallDataset() { fs::remove_all(root); }
  std::string bytes() const { return slurp(mdb); }
  // The leaf node of the record with key `i` of a split (big-endian 8-byte key, F_BIGDATA flag, 8-byte key
  // size): returns the offset of its node header (size lo/hi, flags, ksize).
  static size_t find_record_node(const std::string& b, int64_t i) {
    std::string key(8, '\0');
    for (int k = 0; k < 8; ++k) key[size_t(k)] = char((uint64_t(i) >> (8 * (7 - k))) & 0xff);
    const std::string pat = std::string("\x01\x00\x08\x00", 4) + key;
    size_t p = b.rfind(pat);
    return p == std::string::npos ? p : p - 4;
  }
};
}  // namespace

TEST(Lmdb, TruncatedDataFileIsAnError) {
  SmallDataset d("lmdb_trunc");
  const std::string b = d.bytes();
  write(d.mdb, b.substr(0, b.size() / 2));
  std::string r = run_bounded([&] {
    auto ds = data::Dataset::open(d.dir);
    for (int sp = 0; sp < data::kNumSplits; ++sp)
      for (int64_t i = 0; i < ds->size(sp); ++i) (void)ds->record(sp, i);
  });
  EXPECT_ERROR_HAS(r, "truncated");
}

TEST(Lmdb, RecordPointingOutsideTheFileIsAnError) {
  SmallDataset d("lmdb_pgno");
  std::string b = d.bytes();
  const size_t node = SmallDataset::find_record_node(b, 2);
  ASSERT_NE(node, std::string::npos) << "record node not found";
  const uint64_t far = uint64_t(1) << 40;  // overflow page number far beyond the file
  std::memcpy(&b[node + 8 + 8], &far, 8);
  write(d.mdb, b);
  std::string r = run_bounded([&] {
    auto ds = data::Dataset::open(d.dir);
    for (int sp = 0; sp < data::kNumSplits; ++sp)
      for (int64_t i = 0; i < ds->size(sp); ++i) (void)ds->record(sp, i);
  });
  EXPECT_ERROR_HAS(r, "corrupt LMDB file");
}

TEST(Lmdb, RecordSizeBeyondTheFileIsAnError) {
  SmallDataset d("lmdb_size");
  std::string b = d.bytes();
  const size_t node = SmallDataset::find_record_node(b, 2);
  ASSERT_NE(node, std::string::npos);
  const uint32_t size = 48u << 20;  // under the 64 MiB record limit, far beyond the 100 kB file
  const uint16_t lo = uint16_t(size & 0xffff), hi = uint16_t(size >> 16);
  std::memcpy(&b[node], &lo, 2);
  std::memcpy(&b[node + 2], &hi, 2);
  write(d.mdb, b);
  std::string r = run_bounded([&] {
    auto ds = data::Dataset::open(d.dir);
    for (int sp = 0; sp < data::kNumSplits; ++sp)
      for (int64_t i = 0; i < ds->size(sp); ++i) (void)ds->record(sp, i);
  });
  EXPECT_ERROR_HAS(r, "runs beyond the database");
}

TEST(Lmdb, CleanDatasetVerifies) {
  SmallDataset d("lmdb_ok");
  auto info = data::check_lmdb_file(d.mdb);
  EXPECT_EQ(info.entries.at("train"), 3u);
  EXPECT_EQ(info.entries.at("meta"), 1u);
  auto rep = data::verify_dataset(d.dir, false);
  EXPECT_TRUE(rep.ok()) << rep.line();
  EXPECT_EQ(rep.records[0] + rep.records[1] + rep.records[2], 9);
}

TEST(Lmdb, VerifyFindsARecordInconsistentWithItsWords) {
  const std::string root = test::temp_dir("verify_bad");
  const auto g = craft::small_geometry();
  const Skeleton& sk = skeleton_by_name("ted_expressive");
  data::DatasetMeta m = craft::small_meta(sk);
  m.words.add("hello");
  m.words.add("world");
  m.speakers.add("s");
  {
    data::DatasetWriter w(root + "/ds", false, int64_t(64) << 20);
    auto r = craft::small_record(g, sk, 0, m.words);
    w.add(0, r);
    r.word_slots = torch::full({g.n_poses}, int64_t(4), torch::kInt64);  // slots that no word gives
    w.add(0, r);
    w.finish(m);
  }
  auto rep = data::verify_dataset(root + "/ds", false);
  EXPECT_EQ(rep.bad, 1) << rep.line();
  ASSERT_FALSE(rep.problems.empty());
  EXPECT_NE(rep.problems[0].find("train record 1"), std::string::npos) << rep.problems[0];
  fs::remove_all(root);
}

// ---- finding 9: temporary files -----------------------------------------------------------------------------

// The temp name used to be "<out>.tmp.<pid>", opened with O_TRUNC following symlinks: a link planted
// under that name redirected the write into any file the user could write.
TEST(TempFiles, PlantedSymlinkIsNotFollowed) {
  const std::string d = test::temp_dir("tmp_symlink");
  write(d + "/victim", "precious");
  const std::string out = d + "/out.bin";
  fs::create_symlink(d + "/victim", out + ".tmp." + std::to_string(::getpid()));
  write_bytes_atomic(out, "new content");
  EXPECT_EQ(slurp(d + "/victim"), "precious");
  EXPECT_EQ(slurp(out), "new content");
  fs::remove_all(d);
}

TEST(TempFiles, NamesAreUnpredictableHiddenAndExclusive) {
  const std::string d = test::temp_dir("tmp_names");
  const std::string a = temp_path_for(d + "/x.mp4"), b = temp_path_for(d + "/x.mp4");
  EXPECT_NE(a, b);
  EXPECT_TRUE(fs::is_regular_file(a) && fs::is_regular_file(b));
  EXPECT_TRUE(is_temp_name(fs::path(a).filename().string())) << a;
  EXPECT_EQ(fs::path(a).filename().string()[0], '.');
  write(a, "data");
  rename_atomic(a, d + "/x.mp4");
  EXPECT_EQ(slurp(d + "/x.mp4"), "data");
  // A crashed writer's leftovers are recognised and removed; other files are not touched.
  write(d + "/keep.tmp", "k");
  write(d + "/.x.mp4.notatag.tmp", "k");
  EXPECT_EQ(remove_stale_temps(d), 1);
  EXPECT_FALSE(fs::exists(b));
  EXPECT_TRUE(fs::exists(d + "/keep.tmp") && fs::exists(d + "/.x.mp4.notatag.tmp") && fs::exists(d + "/x.mp4"));
  fs::remove_all(d);
}

// The dataset builder's ".partial.<pid>" folder was predictable too: a link planted there made LMDB write
// into the link's target.
TEST(TempFiles, DatasetBuildFolderIsNotPredictable) {
  const std::string d = test::temp_dir("tmp_partial");
  const std::string a = make_temp_dir_for(d + "/ds"), b = make_temp_dir_for(d + "/ds/");
  EXPECT_NE(a, b);
  EXPECT_TRUE(is_temp_name(fs::path(a).filename().string())) << a;
  EXPECT_EQ(fs::status(a).permissions() & fs::perms::all, fs::perms::owner_all);
  remove_tree(a);
  remove_tree(b);
  fs::create_directories(d + "/victim");
  fs::create_symlink(d + "/victim", d + "/ds.partial." + std::to_string(::getpid()));
  craft::write_small_dataset(d + "/ds", 1);
  EXPECT_TRUE(fs::is_empty(d + "/victim"));
  EXPECT_TRUE(fs::exists(d + "/ds/data.mdb"));
  fs::remove_all(d);
}

// The folder replaced at the end of a build was checked only when the build started.
TEST(TempFiles, DatasetReplacementRechecksTheTarget) {
  const std::string d = test::temp_dir("tmp_recheck");
  craft::write_small_dataset(d + "/ds", 1);
  std::string r = run_bounded([&] {
    data::DatasetWriter w(d + "/ds", true, int64_t(64) << 20);
    fs::rename(d + "/ds", d + "/old");  // meanwhile, something else appears under the name
    fs::create_directories(d + "/ds");
    write(d + "/ds/precious", "p");
    data::DatasetMeta m;
    w.finish(m);
  });
  EXPECT_ERROR_HAS(r, "no longer empty or a dataset");
  EXPECT_EQ(slurp(d + "/ds/precious"), "p");
  fs::remove_all(d);
}

TEST(TempFiles, RemoveTreeNeverFollowsLinks) {
  const std::string d = test::temp_dir("tmp_rmtree");
  fs::create_directories(d + "/victim/sub");
  write(d + "/victim/sub/f", "v");
  fs::create_directories(d + "/t/a/b");
  write(d + "/t/a/b/file", "x");
  fs::create_directory_symlink(d + "/victim", d + "/t/a/link");
  fs::create_symlink(d + "/victim/sub/f", d + "/t/flink");
  remove_tree(d + "/t");
  EXPECT_FALSE(fs::exists(fs::symlink_status(d + "/t")));
  EXPECT_EQ(slurp(d + "/victim/sub/f"), "v");
  fs::remove_all(d);
}

// ---- finding 10: overflowing casts, token blow-up, manifest paths -------------------------------------------

// Frame numbers whose difference overflows int64 and times whose difference is inf (then inf/inf = NaN cast
// to an index: an out-of-bounds write in word_slots).
TEST(StoreRecord, HostileFramesAndTimesAreRefused) {
  const auto g = craft::small_geometry();
  const Skeleton& sk = skeleton_by_name("ted_expressive");
  Vocab words;
  words.add("hello");
  auto r = craft::small_record(g, sk, 0, words);
  r.start_frame = -2;
  r.end_frame = INT64_MAX;
  EXPECT_THROW(data::parse_record(data::serialize_record(r), g, sk, "rec"), Error);
  r = craft::small_record(g, sk, 0, words);
  r.start_time = -1e308;
  r.end_time = 1e308;
  r.words = {{"hello", 1e308, 1e308}};
  const std::string bytes = data::serialize_record(r);
  std::string res = run_bounded([&] {
    auto back = data::parse_record(bytes, g, sk, "rec");
    (void)data::crop_record(back, g, &words);
  });
  EXPECT_ERROR_HAS(res, "out of range");
}

// A TextGrid followed by ten million junk numbers: every token used to be materialised (48+ bytes each).
TEST(Words, TextGridTokensAreNotMaterialised) {
  std::string tg =
      "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = 0\nxmax = 1\ntiers? <exists>\nsize = 1\n"
      "item []:\n item [1]:\n class = \"IntervalTier\"\n name = \"words\"\n xmin = 0\n xmax = 1\n"
      " intervals: size = 1\n intervals [1]:\n xmin = 0\n xmax = 1\n text = \"hello\"\n";
  tg.reserve(tg.size() + 20000000);
  for (int k = 0; k < 10000000; ++k) tg += "1 ";
  std::string r = run_bounded([&] {
    auto w = parse_words(tg, "junk.TextGrid");
    require(w.size() == 1 && w[0].word == "hello", "test", "wrong words");
  }, uint64_t(256) << 20, 30);
  EXPECT_EQ(r, "ok");
}

TEST(Manifest, PathsOutsideTheClipsFolderAreFound) {
  const std::string d = test::temp_dir("manifest_paths");
  fs::create_directories(d + "/clips/sub");
  fs::create_directories(d + "/other");
  fs::create_directory_symlink(d + "/other", d + "/clips/sub/out");
  const std::string text =
      "{\"name\": \"a\", \"audio\": \"a.wav\", \"keypoints\": \"sub/a.npy\", \"fps\": 15, \"words\": \"a.TextGrid\"}\n"
      "{\"name\": \"b\", \"audio\": \"../other/b.wav\", \"keypoints\": \"" + d + "/other/b.npy\", \"fps\": 15, "
      "\"words\": \"sub/out/b.TextGrid\"}\n"
      // A transcript is a path only when such a file exists: c's text is not one, d's file lies outside.
      "{\"name\": \"c\", \"audio\": \"c.wav\", \"keypoints\": \"c.npy\", \"fps\": 15, \"transcript\": \"/ hello ..\"}\n"
      "{\"name\": \"d\", \"audio\": \"d.wav\", \"keypoints\": \"d.npy\", \"fps\": 15, \"transcript\": \"../other/d.txt\"}\n";
  std::ofstream(d + "/other/d.txt") << "hello world\n";
  auto clips = data::parse_manifest(text, "clips.jsonl");
  ASSERT_EQ(clips.size(), 4u);
  EXPECT_FALSE(clips[2].has_words());
  auto out = data::paths_outside(clips, d + "/clips");
  ASSERT_EQ(out.size(), 4u);
  for (size_t i = 0; i < 3; ++i) EXPECT_EQ(out[i].rfind("b: ", 0), 0u) << out[i];
  EXPECT_EQ(out[3].rfind("d: ../other/d.txt", 0), 0u) << out[3];
  EXPECT_THROW(data::parse_manifest("{\"name\": \"x\"}\n", "m"), Error);
  fs::remove_all(d);
}
