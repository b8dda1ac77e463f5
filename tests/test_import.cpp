// Tests of checkpoint import: zip reader, restricted pickle interpreter, torch checkpoint reader, the HA2G
// mapping (convert/) and `ha2g import` on good and hostile inputs.
#include <torch/torch.h>

#include <zip.h>

#include <cstring>
#include <functional>
#include <optional>
#include <filesystem>
#include <fstream>

#include "common/error.h"
#include "io/pickle.h"
#include "io/zip_reader.h"
#include "testing.h"

#if __has_include("convert/import.h")
#include "convert/import.h"
#define HA2G_HAVE_CONVERT 1
#endif
#if __has_include("parity/parity.h")
#include "parity/parity.h"
#endif

using namespace ha2g;
namespace pk = ha2g::pickle;

namespace {

// Minimal pickle writer for hand-made test streams (protocol 2 opcodes).
struct P {
  std::string b = "\x80\x02";
  P& op(char c) { b.push_back(c); return *this; }
  P& raw(std::string_view s) { b.append(s); return *this; }
  P& u32(uint32_t v) { for (int k = 0; k < 4; ++k) b.push_back(char((v >> (8 * k)) & 0xff)); return *this; }
  P& str(std::string_view s) { op('X').u32(uint32_t(s.size())); return raw(s); }
  P& bytes(std::string_view s) { op('B').u32(uint32_t(s.size())); return raw(s); }
  P& i(int64_t v) {
    if (v >= 0 && v < 256) return op('K').op(char(v));
    op('J');
    return u32(uint32_t(int32_t(v)));
  }
  P& f(double v) {
    uint64_t u;
    std::memcpy(&u, &v, 8);
    op('G');
    for (int k = 7; k >= 0; --k) b.push_back(char((u >> (8 * k)) & 0xff));
    return *this;
  }
  P& glob(std::string_view m, std::string_view n) { op('c').raw(m).op('\n').raw(n).op('\n'); return *this; }
  P& mark() { return op('('); }
  P& tuple() { return op('t'); }
  P& put(int k) { return op('q').op(char(k)); }
  P& get(int k) { return op('h').op(char(k)); }
  std::string done() { return b + "."; }
};

pk::Options opts() {
  pk::Options o;
  o.source = "test.pkl";
  o.object_classes = {"argparse.Namespace"};
  return o;
}

void expect_error(const std::string& data, const std::string& needle = "", pk::Options o = opts()) {
  try {
    pk::unpickle(data, o);
    ADD_FAILURE() << "no error, expected one containing '" << needle << "'";
  } catch (const Error& e) {
    if (!needle.empty()) EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

// A small torch.save-like archive: OrderedDict {'a': (2,3) float32, 'b': view of a's storage, 'c': int64}.
std::string tensor_pickle() {
  P p;
  p.glob("collections", "OrderedDict").put(0).op(')').op('R').put(1);
  p.mark();
  // 'a': _rebuild_tensor_v2(pid('storage', FloatStorage, '0', 'cpu', 8), 0, (2,3), (3,1), False, OrderedDict())
  p.str("a").glob("torch._utils", "_rebuild_tensor_v2").put(2);
  p.mark().mark().str("storage").glob("torch", "FloatStorage").put(3).str("0").str("cpu").i(8).tuple().op('Q').put(4);
  p.i(0).i(2).i(3).op('\x86').i(3).i(1).op('\x86').op('\x89').get(0).op(')').op('R').tuple().op('R');
  // 'b': same storage, offset 2, size (3,), stride (2,)
  p.str("b").get(2).mark().get(4).i(2).i(3).op('\x85').i(2).op('\x85').op('\x89').get(0).op(')').op('R').tuple().op('R');
  // 'c': LongStorage '1' of 2 elements
  p.str("c").get(2).mark().mark().str("storage").glob("torch", "LongStorage").str("1").str("cuda:0").i(2).tuple().op('Q');
  p.i(0).i(2).op('\x85').i(1).op('\x85').op('\x89').get(0).op(')').op('R').tuple().op('R');
  p.op('u');
  return p.done();
}

std::string make_zip(const std::vector<std::pair<std::string, std::string>>& files, const std::string& path) {
  int err = 0;
  zip_t* z = zip_open(path.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &err);
  EXPECT_NE(z, nullptr);
  for (const auto& [name, data] : files) {
    zip_source_t* s = zip_source_buffer(z, data.data(), data.size(), 0);
    zip_int64_t idx = zip_file_add(z, name.c_str(), s, ZIP_FL_OVERWRITE);
    EXPECT_GE(idx, 0);
    zip_set_file_compression(z, zip_uint64_t(idx), ZIP_CM_STORE, 0);
  }
  EXPECT_EQ(zip_close(z), 0);
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

std::string storage_bytes_f32() {
  std::string s(8 * 4, '\0');
  for (int k = 0; k < 8; ++k) {
    float v = float(k) + 0.5f;
    std::memcpy(&s[size_t(k) * 4], &v, 4);
  }
  return s;
}
std::string storage_bytes_i64() {
  std::string s(16, '\0');
  int64_t a = -7, b = 1LL << 40;
  std::memcpy(&s[0], &a, 8);
  std::memcpy(&s[8], &b, 8);
  return s;
}

std::string make_torch_zip(const std::string& path, const std::string& prefix = "my_weights",
                           std::string pkl = tensor_pickle(), std::string s0 = storage_bytes_f32()) {
  return make_zip({{prefix + "/data.pkl", pkl}, {prefix + "/data/0", s0}, {prefix + "/data/1", storage_bytes_i64()},
                   {prefix + "/version", "3\n"}},
                  path);
}

}  // namespace

// ---------------- pickle interpreter ----------------

TEST(Pickle, ScalarsContainersAndMemo) {
  P p;
  p.op('}').put(0).mark();
  p.str("i").i(-5).str("big").op('\x8a').op('\x05').raw(std::string("\x00\x00\x00\x00\x01", 5));
  p.str("f").f(0.25).str("t").op('\x88').str("n").op('N').str("by").bytes(std::string("\x00\xff", 2));
  p.str("l").op(']').put(1).mark().i(1).i(2).op('e');
  p.str("l2").get(1);  // the same list object
  p.str("tup").i(7).op('\x85').str("i").i(6);  // duplicate key overwrites in place
  p.op('u');
  pk::Tree t = pk::unpickle(p.done(), opts());
  const pk::Value& r = t.root();
  ASSERT_TRUE(r.is(pk::Type::Dict));
  EXPECT_EQ(r.keys(), (std::vector<std::string>{"i", "big", "f", "t", "n", "by", "l", "l2", "tup"}));
  EXPECT_EQ(r.at("i", "x").as_int("i"), 6);
  EXPECT_EQ(r.at("big", "x").as_int("big"), int64_t(1) << 32);
  EXPECT_DOUBLE_EQ(r.at("f", "x").as_number("f"), 0.25);
  EXPECT_TRUE(r.at("t", "x").as_bool("t"));
  EXPECT_TRUE(r.at("n", "x").is(pk::Type::None));
  EXPECT_EQ(r.at("by", "x").s, std::string("\x00\xff", 2));
  EXPECT_EQ(r.get("l"), r.get("l2"));
  EXPECT_EQ(r.at("l", "x").items.size(), 2u);
  EXPECT_EQ(pk::to_json(r)["tup"], nlohmann::json::array({7}));
  EXPECT_EQ(r.get("missing"), nullptr);
  EXPECT_THROW(r.at("missing", "args"), Error);
  EXPECT_THROW(r.at("f", "x").as_str("f"), Error);
}

TEST(Pickle, NegativeAndWideIntegers) {
  P p;
  p.mark().i(-1).op('\x8a').op('\x01').op('\xff').op('\x8a').op('\x00').op('M').op('\x34').op('\x12').tuple();
  pk::Tree t = pk::unpickle(p.done(), opts());
  ASSERT_EQ(t.root().items.size(), 4u);
  EXPECT_EQ(t.root().items[0]->i, -1);
  EXPECT_EQ(t.root().items[1]->i, -1);
  EXPECT_EQ(t.root().items[2]->i, 0);
  EXPECT_EQ(t.root().items[3]->i, 0x1234);
  P q;
  q.op('\x8a').op('\x09').raw(std::string("\0\0\0\0\0\0\0\0\x01", 9));
  expect_error(q.done(), "64 bits");
}

TEST(Pickle, NamespaceObjectAndNumpyArray) {
  // argparse.Namespace() with BUILD({'hidden_size': 48}); a numpy float32 array (2,2) via _reconstruct.
  P p;
  p.mark();
  p.glob("argparse", "Namespace").op(')').op('\x81').op('}').str("hidden_size").i(48).op('s').op('b');
  p.glob("numpy.core.multiarray", "_reconstruct").glob("numpy", "ndarray").i(0).op('\x85');
  p.glob("_codecs", "encode").str("b").str("latin1").op('\x86').op('R').op('\x87').op('R');
  std::string raw(16, '\0');
  float vals[4] = {1.f, -2.f, 3.5f, 1e-3f};
  std::memcpy(raw.data(), vals, 16);
  std::string latin;  // bytes as the str _codecs.encode(…, 'latin1') expects: UTF-8 of code points 0..255
  for (unsigned char c : raw) {
    if (c < 0x80) latin.push_back(char(c));
    else { latin.push_back(char(0xC0 | (c >> 6))); latin.push_back(char(0x80 | (c & 0x3F))); }
  }
  p.mark().i(1).i(2).i(2).op('\x86').glob("numpy", "dtype").str("f4").op('\x89').op('\x88').op('\x87').op('R');
  p.mark().i(3).str("<").op('N').op('N').op('N').i(-1).i(-1).i(0).tuple().op('b');
  p.op('\x89').glob("_codecs", "encode").str(latin).str("latin1").op('\x86').op('R').tuple().op('b');
  p.tuple();
  pk::Tree t = pk::unpickle(p.done(), opts());
  const auto& items = t.root().items;
  ASSERT_EQ(items.size(), 2u);
  ASSERT_TRUE(items[0]->is(pk::Type::Object));
  EXPECT_EQ(items[0]->s, "argparse.Namespace");
  EXPECT_EQ(items[0]->at("hidden_size", "args").as_int("h"), 48);
  ASSERT_TRUE(items[1]->is(pk::Type::Tensor));
  EXPECT_TRUE(items[1]->numpy);
  EXPECT_TRUE(torch::equal(items[1]->tensor, torch::tensor({1.f, -2.f, 3.5f, 1e-3f}).view({2, 2})));
}

TEST(Pickle, RefusesUnknownGlobals) {
  P p;
  p.glob("os", "system").str("echo hacked").op('\x85').op('R');
  expect_error(p.done(), "refused global 'os.system'");
  P q;  // STACK_GLOBAL (protocol 4)
  q.str("builtins").str("eval").op('\x93');
  expect_error(q.done(), "refused global 'builtins.eval'");
  P r;  // an allowed class name that the caller did not allow
  r.glob("model.vocab", "Vocab").op(')').op('\x81');
  expect_error(r.done(), "model.vocab.Vocab");
  P s;  // calling an allowed non-callable
  s.glob("torch", "FloatStorage").op(')').op('R');
  expect_error(s.done(), "not allowed");
  expect_error(std::string("\x80\x02") + "i__main__\nX\n.", "INST");
  expect_error(std::string("\x80\x02\x82\x01."), "extension");
}

TEST(Pickle, MalformedStreamsAreErrors) {
  std::string good = tensor_pickle();
  // Every truncation of a valid stream is a clean Error (never a crash or a hang).
  pk::Options o = opts();
  o.load_storage = [](const pk::StorageRequest& rq) { return torch::zeros({rq.numel}, torch::TensorOptions().dtype(rq.dtype)); };
  EXPECT_NO_THROW(pk::unpickle(good, o));
  for (size_t n = 0; n + 1 < good.size(); ++n) EXPECT_THROW(pk::unpickle(good.substr(0, n), o), Error) << n;
  expect_error(std::string("\x80\x02X\xff\xff\xff\xff", 7), "truncated");        // huge declared string
  expect_error(std::string("\x80\x02\x8d\xff\xff\xff\xff\xff\xff\xff\x7f", 11), "truncated");
  expect_error(std::string("\x80\x02h\x05.", 5), "memo key 5");
  expect_error(std::string("\x80\x02\x30.", 4), "underflow");
  expect_error(std::string("\x80\x02}]]s.", 6), "unhashable");
  expect_error(std::string("\x80\x09.", 3), "protocol");
  expect_error(std::string("\x80\x02\xff.", 4), "opcode");
  expect_error(std::string("\x80\x02N", 3), "STOP");
}

TEST(Pickle, RecursionBombsAreBounded) {
  // 1e6 nested MARKs: refused by the MARK limit.
  expect_error("\x80\x02" + std::string(1000000, '(') + ".", "MARK");
  // A list nested 100000 deep builds fine (arena) but consumers refuse it instead of recursing.
  std::string deep = "\x80\x02";
  for (int k = 0; k < 100000; ++k) deep += "]";
  for (int k = 0; k < 99999; ++k) deep += "a";
  deep += ".";
  pk::Tree t = pk::unpickle(deep, opts());
  EXPECT_THROW(pk::to_json(t.root()), Error);
  // A list containing itself: no hang, no leak, bounded consumers.
  pk::Tree c = pk::unpickle(std::string("\x80\x02]q\x00h\x00" "a.", 9), opts());
  EXPECT_EQ(c.root().items.at(0), &c.root());
  EXPECT_THROW(pk::to_json(c.root()), Error);
  // Stack / value limits.
  pk::Options o = opts();
  o.limits.max_values = 1000;
  expect_error("\x80\x02" + std::string(5000, 'N') + ".", "values", o);
  o.limits.max_stack = 100;
  o.limits.max_values = 100000;
  expect_error("\x80\x02" + std::string(5000, 'N') + ".", "stack", o);
}

TEST(Pickle, TensorViewsAreValidated) {
  pk::Options o = opts();
  o.load_storage = [](const pk::StorageRequest& rq) { return torch::arange(rq.numel).to(rq.dtype); };
  pk::Tree t = pk::unpickle(tensor_pickle(), o);
  const pk::Value& r = t.root();
  ASSERT_TRUE(r.ordered);
  const pk::Value& a = r.at("a", "sd");
  const pk::Value& b = r.at("b", "sd");
  EXPECT_TRUE(torch::equal(a.tensor, torch::arange(6).to(torch::kFloat32).view({2, 3})));
  EXPECT_TRUE(torch::equal(b.tensor, torch::tensor({2.f, 4.f, 6.f})));
  EXPECT_EQ(a.ref.storage_key, b.ref.storage_key);
  EXPECT_EQ(b.ref.offset, 2);
  EXPECT_EQ(b.ref.strides, (std::vector<int64_t>{2}));
  EXPECT_TRUE(a.tensor.storage().is_alias_of(b.tensor.storage()));  // they alias
  EXPECT_EQ(r.at("c", "sd").tensor.scalar_type(), torch::kInt64);
  // View reaching beyond its storage: storage of 8, view (3,) stride 2 from offset 4 → index 8.
  std::string bad = tensor_pickle();
  size_t at = bad.find(std::string("K\x02K\x03\x85K\x02\x85", 8));
  ASSERT_NE(at, std::string::npos);
  bad[at + 1] = '\x04';
  expect_error(bad, "beyond its storage", o);
  // The same storage key with another dtype.
  std::string two = tensor_pickle();
  size_t s1 = two.find(std::string("X\x01\x00\x00\x00" "1", 6));
  ASSERT_NE(s1, std::string::npos);
  two[s1 + 5] = '0';
  expect_error(two, "two different", o);
}

// ---------------- zip + torch checkpoint ----------------

TEST(TorchCheckpoint, ArbitraryPrefixAliasesAndMetaMode) {
  std::string dir = test::temp_dir("imp_zip");
  std::string path = dir + "/any_name.bin";
  make_torch_zip(path, "some_other_stem");
  pk::TorchCheckpoint ck = pk::load_torch_checkpoint(path);
  EXPECT_EQ(ck.prefix, "some_other_stem");
  EXPECT_EQ(ck.format_version, 3);
  ASSERT_EQ(ck.storages.size(), 2u);
  EXPECT_EQ(ck.storages.at("1").location, "cuda:0");
  const pk::Value& r = ck.root();
  EXPECT_TRUE(torch::equal(r.at("a", "x").tensor, (torch::arange(6).to(torch::kFloat32) + 0.5).view({2, 3})));
  EXPECT_TRUE(torch::equal(r.at("c", "x").tensor, torch::tensor({int64_t(-7), int64_t(1) << 40})));
  pk::TorchLoadOptions meta;
  meta.load_data = false;
  pk::TorchCheckpoint m = pk::load_torch_checkpoint(path, meta);
  EXPECT_TRUE(m.root().at("a", "x").tensor.is_meta());
  EXPECT_EQ(m.root().at("b", "x").tensor.sizes().vec(), (std::vector<int64_t>{3}));
}

TEST(TorchCheckpoint, HostileArchivesAreErrors) {
  std::string dir = test::temp_dir("imp_bad");
  std::string good = make_torch_zip(dir + "/good.bin");
  auto bad_file = [&](const std::string& name, const std::string& bytes, const std::string& needle) {
    std::string p = dir + "/" + name;
    std::ofstream(p, std::ios::binary) << bytes;
    try {
      pk::load_torch_checkpoint(p);
      ADD_FAILURE() << name << ": no error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << name << ": " << e.what();
    }
  };
  // Truncated archives (central directory lost or cut through).
  for (size_t n : {size_t(0), size_t(10), good.size() / 2, good.size() - 30, good.size() - 1})
    bad_file("trunc" + std::to_string(n) + ".bin", good.substr(0, n), "");
  // Legacy (pre-1.6) torch.save stream: starts with a protocol-2 pickle.
  bad_file("legacy.bin", std::string("\x80\x02\x8a\x0a\x6c\xfc\x9c\x46\xf9\x20\x6a\xa8\x50\x19.", 15), "legacy");
  bad_file("text.bin", "hello world, not a zip", "not a ZIP");
  // Declared storage size (8 floats) vs entry bytes (7 floats).
  make_torch_zip(dir + "/short.bin", "w", tensor_pickle(), storage_bytes_f32().substr(0, 28));
  EXPECT_THROW(pk::load_torch_checkpoint(dir + "/short.bin"), Error);
  // Missing storage entry, missing data.pkl, two data.pkl.
  make_zip({{"w/data.pkl", tensor_pickle()}, {"w/data/0", storage_bytes_f32()}}, dir + "/nostore.bin");
  EXPECT_THROW(pk::load_torch_checkpoint(dir + "/nostore.bin"), Error);
  make_zip({{"w/other.pkl", "x"}}, dir + "/nopkl.bin");
  EXPECT_THROW(pk::load_torch_checkpoint(dir + "/nopkl.bin"), Error);
  make_zip({{"a/data.pkl", tensor_pickle()}, {"b/data.pkl", tensor_pickle()}}, dir + "/two.bin");
  EXPECT_THROW(pk::load_torch_checkpoint(dir + "/two.bin"), Error);
  // Unknown global inside a real archive.
  P p;
  p.glob("os", "system").str("rm -rf /").op('\x85').op('R');
  make_torch_zip(dir + "/evil.bin", "w", p.done());
  try {
    pk::load_torch_checkpoint(dir + "/evil.bin");
    ADD_FAILURE() << "evil.bin loaded";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("os.system"), std::string::npos) << e.what();
  }
  // Corrupted storage bytes fail the CRC check.
  std::string flipped = good;
  size_t at = flipped.find(storage_bytes_f32().substr(4, 8));
  ASSERT_NE(at, std::string::npos);
  flipped[at] ^= 0x40;
  bad_file("crc.bin", flipped, "");
  EXPECT_THROW(pk::load_torch_checkpoint(dir + "/missing.bin"), Error);
}

TEST(ZipReader, FromMemoryAndLimits) {
  std::string dir = test::temp_dir("imp_zipmem");
  std::string bytes = make_zip({{"x/a.txt", "hello"}, {"x/b", std::string(1000, 'z')}}, dir + "/m.zip");
  ZipReader z = ZipReader::from_memory(bytes, "mem.zip");
  ASSERT_EQ(z.entries().size(), 2u);
  EXPECT_EQ(z.read("x/a.txt"), "hello");
  EXPECT_EQ(z.find("nope"), nullptr);
  EXPECT_THROW(z.read("nope"), Error);
  EXPECT_THROW(z.read(*z.find("x/b"), 10), Error);  // over the caller's limit
  ZipLimits few;
  few.max_entries = 1;
  EXPECT_THROW(ZipReader::from_memory(bytes, "mem.zip", few), Error);
  EXPECT_THROW(ZipReader::from_memory(bytes.substr(0, bytes.size() - 5), "cut.zip"), Error);
}

// ---------------- HA2G mapping (convert/) and the CLI ----------------
#ifdef HA2G_HAVE_CONVERT
#include "modelfile/model_file.h"
#include "model/ha2g_model.h"
#include "model/weights.h"

namespace {

const char* storage_name(torch::ScalarType t) {
  switch (t) {
    case torch::kFloat32: return "FloatStorage";
    case torch::kInt64: return "LongStorage";
    default: return "DoubleStorage";
  }
}

// Writes `dicts` (name → state dict; std::nullopt = None) the way
// torch.save({'pose_dim':…, 'epoch':…, <what `extra` pickles>, name: state_dict, …}) lays them out.
void save_like_torch(const std::string& path, const std::vector<std::pair<std::string, std::optional<StateDict>>>& dicts,
                     int64_t pose_dim, const std::function<void(P&)>& extra = {}) {
  P p;
  p.op('}').mark().str("pose_dim").i(pose_dim).str("epoch").i(5);
  if (extra) extra(p);
  std::vector<std::pair<std::string, std::string>> files;
  int key = 0;
  for (const auto& [dict_name, sd] : dicts) {
    p.str(dict_name);
    if (!sd) {
      p.op('N');
      continue;
    }
    p.glob("collections", "OrderedDict").op(')').op('R').mark();
    for (const auto& [name, t0] : *sd) {
      torch::Tensor t = t0.contiguous();
      if (t.scalar_type() != torch::kFloat32 && t.scalar_type() != torch::kInt64) t = t.to(torch::kFloat64);
      const std::string k = std::to_string(key++);
      p.str(name).glob("torch._utils", "_rebuild_tensor_v2");
      p.mark().mark().str("storage").glob("torch", storage_name(t.scalar_type())).str(k).str("cpu").i(t.numel()).tuple().op('Q');
      p.i(0).mark();
      for (int64_t s : t.sizes()) p.i(s);
      p.tuple().mark();
      for (int64_t s : t.strides()) p.i(s);
      p.tuple().op('\x89').glob("collections", "OrderedDict").op(')').op('R').tuple().op('R');
      files.push_back({"ae/data/" + k, std::string(static_cast<const char*>(t.data_ptr()), size_t(t.numel()) * t.element_size())});
    }
    p.op('u');
  }
  p.op('u');
  files.push_back({"ae/data.pkl", p.done()});
  make_zip(files, path);
}

void save_like_torch(const std::string& path, const std::string& dict_name, const StateDict& sd, int64_t pose_dim) {
  save_like_torch(path, {{dict_name, sd}}, pose_dim);
}

// A pickled model.vocab.Vocab of `words` (index = position), as the published training scripts save it.
void pickle_vocab(P& p, const std::string& name, const std::vector<std::string>& words) {
  p.glob("model.vocab", "Vocab").op(')').op('\x81').op('}').mark();
  p.str("name").str(name).str("n_words").i(int64_t(words.size()));
  p.str("word2index").op('}').mark();
  for (size_t i = 0; i < words.size(); ++i) p.str(words[i]).i(int64_t(i));
  p.op('u').str("index2word").op('}').mark();
  for (size_t i = 0; i < words.size(); ++i) p.i(int64_t(i)).str(words[i]);
  p.op('u').op('u').op('b');
}

}  // namespace

TEST(Import, FgdAutoencoderCheckpoint) {
  std::string dir = test::temp_dir("imp_ae");
  torch::manual_seed(3);
  MotionAE net(MotionAEOptions(126));
  StateDict sd = state_dict(*net);
  save_like_torch(dir + "/checkpoint_best.bin", "gen_dict", sd, 126);
  convert::ImportOptions o;
  o.kind = "ae";
  convert::ImportSummary s = convert::import_checkpoint(dir + "/checkpoint_best.bin", dir + "/fgd.safetensors", o);
  EXPECT_EQ(s.kind, "ae");
  EXPECT_EQ(s.tensors, int64_t(sd.size()));
  MotionAE back = load_fgd_net_file(dir + "/fgd.safetensors");
  StateDict got = state_dict(*back);
  ASSERT_EQ(got.size(), sd.size());
  for (const auto& [k, t] : sd) EXPECT_TRUE(torch::equal(got.at(k), t)) << k;
  // A generator import of an AE checkpoint is refused, and nothing is written.
  o.kind = "ha2g";
  EXPECT_THROW(convert::import_checkpoint(dir + "/checkpoint_best.bin", dir + "/x.safetensors", o), Error);
  EXPECT_FALSE(std::filesystem::exists(dir + "/x.safetensors"));
  // A tensor the network does not have.
  sd["encoder.extra.weight"] = torch::ones({2});
  save_like_torch(dir + "/extra.bin", "gen_dict", sd, 126);
  EXPECT_THROW(convert::import_checkpoint(dir + "/extra.bin", dir + "/y.safetensors", {}), Error);
  EXPECT_FALSE(std::filesystem::exists(dir + "/y.safetensors"));
}

TEST(Import, TedGestureFgdCheckpoint) {
  // What train_feature_extractor.py saves: {'args', 'epoch', 'pose_dim': 27, 'gen_dict'} of
  // EmbeddingNet(args, 27, 34, None, None, None, mode='pose').
  std::string dir = test::temp_dir("imp_tg_ae");
  torch::manual_seed(5);
  EmbeddingNet net(EmbeddingNetOptions(27, 1).mode(EmbedMode::Pose));
  StateDict sd = state_dict(*net);
  const std::string in = dir + "/gesture_autoencoder_checkpoint_best.bin";
  save_like_torch(in, "gen_dict", sd, 27);
  convert::ImportSummary s = convert::import_checkpoint(in, dir + "/tg.safetensors", {});
  EXPECT_EQ(s.kind, "ae");
  EXPECT_EQ(s.tensors, int64_t(sd.size()));
  FeatureNet back = load_feature_net_file(dir + "/tg.safetensors");
  ASSERT_EQ(back.kind(), FgdNet::kEmbeddingNet);
  StateDict got = state_dict(back.module());
  ASSERT_EQ(got.size(), sd.size());
  for (const auto& [k, t] : sd) EXPECT_TRUE(torch::equal(got.at(k), t)) << k;
  // train.py with config/gesture_autoencoder.yml saves the vocabularies too: args.model says what it is.
  save_like_torch(dir + "/train_py.bin", {{"gen_dict", sd}, {"dis_dict", std::nullopt}}, 27, [&](P& p) {
    p.str("args").glob("argparse", "Namespace").op(')').op('\x81').op('}').mark();
    p.str("model").str("gesture_autoencoder").op('u').op('b');
    p.str("lang_model");
    pickle_vocab(p, "words", {"<pad>", "<sos>", "<eos>", "<unk>"});
  });
  EXPECT_EQ(convert::import_checkpoint(dir + "/train_py.bin", dir + "/tg2.safetensors", {}).kind, "ae");
  EXPECT_EQ(load_feature_net_file(dir + "/tg2.safetensors").kind(), FgdNet::kEmbeddingNet);
  // Refused, nothing written: a tensor the network lacks, a missing one, another pose size.
  StateDict extra = sd;
  extra["pose_encoder.extra.weight"] = torch::ones({2});
  save_like_torch(dir + "/extra.bin", "gen_dict", extra, 27);
  EXPECT_THROW(convert::import_checkpoint(dir + "/extra.bin", dir + "/no.safetensors", {}), Error);
  StateDict missing = sd;
  missing.erase("decoder.pre_net.0.weight");
  save_like_torch(dir + "/missing.bin", "gen_dict", missing, 27);
  EXPECT_THROW(convert::import_checkpoint(dir + "/missing.bin", dir + "/no.safetensors", {}), Error);
  save_like_torch(dir + "/dim.bin", "gen_dict", sd, 30);
  EXPECT_THROW(convert::import_checkpoint(dir + "/dim.bin", dir + "/no.safetensors", {}), Error);
  EXPECT_FALSE(std::filesystem::exists(dir + "/no.safetensors"));
}

TEST(Import, BaselineCheckpointsOfEveryKind) {
  const std::string dir = test::temp_dir("imp_baseline");
  // Small sizes (the published literals are config keys with those defaults); the same numbers go into args.
  const std::vector<std::pair<std::string, int64_t>> sizes = {
      {"hidden_size", 8},        {"n_layers", 2},           {"s2g_width1", 4},        {"s2g_width2", 6},
      {"s2g_width3", 8},         {"context_gru_hidden", 8}, {"decoder_gru_hidden", 8}, {"decoder_gru_layers", 2},
      {"conv_dis_hidden", 8},    {"conv_dis_layers", 2}};
  const std::vector<std::string> words = {"<pad>", "<sos>", "<eos>", "<unk>", "hello", "world", "a", "b"};
  const std::vector<std::string> speakers = {"", "alice", "bob"};
  for (const char* kind : {"seq2seq", "speech2gesture", "joint_embedding", "multimodal_context"}) {
    nlohmann::json j = config_to_json(ModelConfig{});
    for (const auto& [k, v] : sizes) j[k] = v;
    j["model"] = kind;
    j["pose_dim"] = 27;
    j["dataset"] = "ted_gesture";
    j["n_words"] = int64_t(words.size());
    j["n_speakers"] = int64_t(speakers.size());
    torch::manual_seed(4);
    BaselineModel model(config_from_json(j, "test config"));
    StateDict gen, dis;
    for (const auto& [k, t] : state_dict(*model)) (k.rfind("gen.", 0) == 0 ? gen : dis)[k.substr(4)] = t;
    auto write = [&](const std::string& path, const std::string& model_arg) {
      std::optional<StateDict> d;
      if (model->discriminator()) d = dis;  // the published dis_dict is None without a discriminator
      save_like_torch(path, {{"gen_dict", gen}, {"dis_dict", d}}, 27, [&](P& p) {
        p.str("args").glob("argparse", "Namespace").op(')').op('\x81').op('}').mark();
        p.str("model").str(model_arg).str("name").str("tiny");
        for (const auto& [k, v] : sizes) p.str(k).i(v);
        p.op('u').op('b');
        p.str("lang_model");
        pickle_vocab(p, "words", words);
        p.str("speaker_model");
        pickle_vocab(p, "speakers", speakers);
      });
    };
    const std::string in = dir + "/" + kind + ".bin", out = dir + "/" + kind + ".safetensors";
    write(in, kind);
    convert::ImportSummary s = convert::import_checkpoint(in, out, {});
    EXPECT_EQ(s.kind, "baseline") << kind;
    EXPECT_EQ(s.tensors, int64_t(gen.size() + (model->discriminator() ? dis.size() : 0))) << kind;
    LoadedBaseline back = load_baseline_file(out);
    EXPECT_EQ(back.config.model, model->config().model) << kind;
    EXPECT_EQ(back.config.dataset, "ted_gesture");
    EXPECT_EQ(back.info.words, words);
    EXPECT_EQ(back.info.speakers[2], "bob");
    StateDict want = state_dict(*model), got = state_dict(*back.model);
    ASSERT_EQ(got.size(), want.size()) << kind;
    for (const auto& [k, t] : want) EXPECT_TRUE(torch::equal(got.at(k), t)) << kind << " " << k;
    // Refused, nothing written: --kind ha2g / ae for a baseline, and args.model saying HA2G.
    for (const char* wrong : {"ha2g", "ae"}) {
      convert::ImportOptions o;
      o.kind = wrong;
      EXPECT_THROW(convert::import_checkpoint(in, dir + "/no.safetensors", o), Error) << wrong;
    }
    write(dir + "/lies.bin", "hierarchy");
    EXPECT_THROW(convert::import_checkpoint(dir + "/lies.bin", dir + "/no.safetensors", {}), Error);
    EXPECT_FALSE(std::filesystem::exists(dir + "/no.safetensors"));
  }
}

TEST(Import, OfficialCheckpointParity) {
  HA2G_REQUIRE_SHARED("parity/official_expressive_set_a.expected.safetensors");
  auto lines = parity::run_all({test::shared_dir() + "/parity/official_expressive_set_a.expected.safetensors"}, false);
  ASSERT_GE(lines.size(), 15u);
  for (const auto& l : lines) EXPECT_TRUE(l.pass) << l.output << " " << l.note;
}

TEST(Import, InfoReadsShapesOnly) {
  HA2G_REQUIRE_SHARED("parity/official_expressive_set_a.bin");
  convert::PublishedCheckpoint ck = convert::read_published_checkpoint(test::shared_dir() + "/parity/official_expressive_set_a.bin", false);
  EXPECT_EQ(convert::detect_kind(ck), "ha2g");
  EXPECT_EQ(ck.state_dicts.size(), 9u);
  EXPECT_EQ(ck.aliases.size(), 84u);
  EXPECT_EQ(ck.lang.n_words, 30);
  EXPECT_EQ(ck.speaker.n_words, 11);
  EXPECT_EQ(ck.lang.index2word.at(0), "<PAD>");
  EXPECT_TRUE(ck.lang.word_embedding_weights.defined());
  std::string text = convert::describe_published(ck, true);
  EXPECT_NE(text.find("gen_dict_6"), std::string::npos);
  EXPECT_NE(text.find("= tcn.network.0.conv1.weight_v"), std::string::npos);
  ModelConfig cfg = convert::config_from_published(ck, {});
  EXPECT_EQ(cfg.hidden_size, 48);
  EXPECT_EQ(cfg.n_layers, 2);
  EXPECT_EQ(cfg.dataset, "ted_expressive");
  EXPECT_TRUE(cfg.quirks.shared_word_embedding);
}

// The imported model file runs the cascade fixture's inputs and reproduces its outputs (each level with its
// own embedding, as the fixture was produced).
TEST(Import, ImportedModelReproducesCascade) {
  HA2G_REQUIRE_SHARED("parity/cascade.safetensors");
  HA2G_REQUIRE_SHARED("parity/official_expressive_set_a.bin");
  std::string dir = test::temp_dir("imp_cascade");
  convert::ImportOptions o;
  o.shared_word_embedding = false;
  convert::import_checkpoint(test::shared_dir() + "/parity/official_expressive_set_a.bin", dir + "/m.safetensors", o);
  LoadedModel m = load_model_file(dir + "/m.safetensors");
  EXPECT_FALSE(m.config.quirks.shared_word_embedding);
  TensorFile fx = load_safetensors(test::shared_dir() + "/parity/cascade.safetensors");
  CascadeInput in;
  const int L = m.model->n_levels();
  ASSERT_EQ(L, 6);
  for (int k = 1; k <= L; ++k) {
    in.audio.push_back(fx.at("in.blend_l" + std::to_string(k)));
    in.eps.push_back(fx.at("in.eps_l" + std::to_string(k)));
  }
  in.text = fx.at("in.text");
  in.vid = fx.at("in.vid");
  in.seed = fx.at("in.target");
  torch::NoGradGuard ng;
  CascadeOutput out = run_cascade(m.model, in);
  for (int k = 1; k <= L; ++k) {
    const torch::Tensor& want = fx.at("out.out_l" + std::to_string(k));
    ASSERT_EQ(out.out[size_t(k - 1)].sizes(), want.sizes());
    EXPECT_LE((out.out[size_t(k - 1)] - want).abs().max().item<double>(), 2.5e-6) << "level " << k;
  }
  // The default import (published loader quirk) gives every level level 6's embedding.
  convert::import_checkpoint(test::shared_dir() + "/parity/official_expressive_set_a.bin", dir + "/q.safetensors", {});
  LoadedModel q = load_model_file(dir + "/q.safetensors");
  StateDict sd = state_dict(*q.model);
  for (int k = 1; k < 6; ++k)
    EXPECT_TRUE(torch::equal(sd.at("g" + std::to_string(k) + ".text_encoder.embedding.weight"), sd.at("g6.text_encoder.embedding.weight")));
  EXPECT_TRUE(q.config.quirks.shared_word_embedding);
}

TEST(Import, CliRefusesBadInputAndWritesNothing) {
  const std::string exe = test::binary_dir() + "/ha2g";
  if (!std::filesystem::exists(exe)) GTEST_SKIP() << "ha2g CLI not built";
  std::string dir = test::temp_dir("imp_cli");
  auto refuse = [&](const std::string& name, const std::string& bytes, const std::string& needle) {
    std::ofstream(dir + "/" + name, std::ios::binary) << bytes;
    std::string out;
    int rc = test::run(exe + " import " + dir + "/" + name + " --out " + dir + "/out.safetensors", &out);
    EXPECT_NE(rc, 0) << name;
    EXPECT_NE(out.find(needle), std::string::npos) << name << ": " << out;
    EXPECT_FALSE(std::filesystem::exists(dir + "/out.safetensors")) << name;
  };
  std::string good = make_torch_zip(dir + "/good.bin");
  refuse("truncated.bin", good.substr(0, good.size() / 2), "error:");
  refuse("legacy.bin", std::string("\x80\x02\x8a\x0a\x6c\xfc\x9c\x46\xf9\x20\x6a\xa8\x50\x19.", 15), "legacy");
  P evil;
  evil.glob("os", "system").str("touch " + dir + "/pwned").op('\x85').op('R');
  refuse("evil.bin", make_torch_zip(dir + "/evil_src.bin", "w", evil.done()), "os.system");
  EXPECT_FALSE(std::filesystem::exists(dir + "/pwned"));
  std::string bomb = "\x80\x02" + std::string(200000, '(') + ".";
  refuse("bomb.bin", make_torch_zip(dir + "/bomb_src.bin", "w", bomb), "MARK");
  refuse("good_but_not_ha2g.bin", good, "not a published HA2G checkpoint");
  std::string out;
  EXPECT_NE(test::run(exe + " import " + dir + "/missing.bin --out " + dir + "/out.safetensors", &out), 0);
  if (!test::shared_dir().empty() && std::filesystem::exists(test::shared_dir() + "/parity/official_expressive_set_a.bin")) {
    EXPECT_EQ(test::run(exe + " import --info " + test::shared_dir() + "/parity/official_expressive_set_a.bin", &out), 0) << out;
    EXPECT_NE(out.find("gen_dict_1"), std::string::npos);
    EXPECT_FALSE(std::filesystem::exists(dir + "/out.safetensors"));
  }
}
#endif
