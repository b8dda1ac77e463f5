// Restricted pickle interpreter and PyTorch zip-checkpoint reader: builds a generic value tree with tensors.
// Security boundary: nothing is ever executed. Only containers, numbers, strings, tensors
// (torch._utils._rebuild_tensor_v2 over persistent-id storages), numpy arrays, collections.OrderedDict and
// caller-listed "attribute map" classes (e.g. argparse.Namespace) are understood; any other global is refused
// with an Error naming it. Sizes, counts and nesting are bounded (Limits).
#pragma once
#include <torch/torch.h>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "io/zip_reader.h"

namespace ha2g::pickle {

enum class Type : uint8_t {
  None, Bool, Int, Float, Str, Bytes, Tuple, List, Set, Dict,
  Object,   // instance of an allowed attribute-map class: `s` = "module.Class", `entries` = attributes
  Global,   // a class/function reference (only allowed ones ever exist): `s` = "module.name"
  Dtype,    // numpy dtype: `s` = descr such as "<f4"
  Storage,  // torch storage from a persistent id: `s` = key, `tensor` = 1-D data
  Tensor,   // torch tensor (a view of its storage) or numpy array (`numpy` = true)
};
const char* type_name(Type t);

// Where a tensor's elements live: tensors with the same storage key alias each other.
struct TensorRef {
  std::string storage_key;  // empty for numpy arrays (their own buffer)
  int64_t offset = 0;       // in elements
  std::vector<int64_t> sizes, strides;
};

struct Value {
  Type type = Type::None;
  bool b = false;
  int64_t i = 0;
  double f = 0;
  std::string s;                                   // Str (UTF-8), Bytes, and the names above
  std::vector<Value*> items;                       // Tuple, List, Set
  std::vector<std::pair<Value*, Value*>> entries;  // Dict items (insertion order), Object attributes
  Value* state = nullptr;                          // Dict: state given by BUILD (OrderedDict._metadata)
  bool ordered = false;                            // Dict: was a collections.OrderedDict
  bool numpy = false;                              // Tensor: from a numpy array
  bool pending = false;                            // Tensor: numpy array still waiting for its BUILD
  int fn = 0;                                      // Global: internal id of the allowed callable
  torch::Tensor tensor;                            // Tensor, Storage
  TensorRef ref;                                   // Tensor
  std::unique_ptr<std::unordered_map<std::string, size_t>> index;  // Dict/Object: key → position in entries

  bool is(Type t) const { return type == t; }
  // Typed accessors; Error naming `where` on a type mismatch.
  const std::string& as_str(const std::string& where) const;
  int64_t as_int(const std::string& where) const;      // Int or Bool
  double as_number(const std::string& where) const;    // Int, Bool or Float
  bool as_bool(const std::string& where) const;
  // Dict item with a string key / Object attribute; nullptr when absent (or not a Dict/Object).
  const Value* get(std::string_view key) const;
  // The same, Error naming `where` when absent.
  const Value& at(std::string_view key, const std::string& where) const;
  // String keys of a Dict / attribute names of an Object, in order (non-string keys are skipped).
  std::vector<std::string> keys() const;
};

struct Limits {
  size_t max_stack = size_t(1) << 20;       // values on the stack
  size_t max_marks = size_t(1) << 14;       // open MARKs (nesting of tuple/list/dict literals)
  size_t max_memo = size_t(1) << 22;        // memo entries
  size_t max_values = size_t(1) << 24;      // values created in total
  size_t max_container = size_t(1) << 24;   // items of one list/dict/tuple/set
  size_t max_depth = 200;                   // nesting accepted by the consumers (json, describe, hashing)
  int max_dims = 32;                        // tensor/array dimensions
  int64_t max_elements = int64_t(1) << 34;  // elements of one array
  // Work budget of one unpickle, in bytes: every value built, container slot, string, dictionary-key
  // signature and array copied is charged, so memoised values reused again and again cannot turn a small
  // file into gigabytes or hours. 0 = 256 MiB + 4 × the pickle's size (a real checkpoint pickle needs < 3×).
  uint64_t max_bytes = 0;
};

// A storage the pickle refers to through a persistent id ('storage', torch.XStorage, key, location, numel).
struct StorageRequest {
  std::string key, location;
  torch::ScalarType dtype = torch::kFloat32;
  int64_t numel = 0;
};
// Returns the 1-D tensor of `numel` elements of that dtype (CPU, or device Meta for metadata-only reads).
using StorageLoader = std::function<torch::Tensor(const StorageRequest&)>;

struct Options {
  Limits limits;
  std::vector<std::string> object_classes;  // "module.Class" names that become attribute maps
  StorageLoader load_storage;               // needed when the pickle has persistent ids
  std::string source;                       // file name for errors
};

// Owns every value of one unpickled stream (an arena, so reference cycles and deep nesting are harmless).
class Tree {
 public:
  const Value& root() const { return *root_; }
  size_t size() const { return arena_.size(); }
  // internal
  Value* make(Type t);
  void set_root(Value* v) { root_ = v; }

 private:
  std::vector<std::unique_ptr<Value>> arena_;
  Value* root_ = nullptr;
};

// Runs the restricted interpreter over one pickle stream. Throws ha2g::Error (naming opts.source and the
// byte offset) on anything malformed, unsupported, refused or over a limit.
Tree unpickle(std::string_view data, const Options& opts);

// JSON view of a value (for configs and vocabularies): dicts with string/int keys → objects, tuples/lists/sets
// → arrays, Object → object of attributes, tensors → {"tensor": dtype, "shape": [...]}, bytes → {"bytes": n}.
// A value shared n times is written n times, so the output is bounded: Error beyond `max_bytes` of JSON
// (strings plus 16 bytes per value).
nlohmann::json to_json(const Value& v, size_t max_depth = 200, uint64_t max_bytes = uint64_t(16) << 20);
// One-line summary (type, length / shape) for listings.
std::string describe(const Value& v);

// ----- PyTorch zip checkpoints (torch.save since PyTorch 1.6) -----

struct StorageInfo {
  torch::ScalarType dtype = torch::kFloat32;
  int64_t numel = 0;
  std::string location;  // as saved ("cpu", "cuda:0"); everything is loaded on the CPU
};

struct TorchCheckpoint {
  Tree tree;
  std::string source;                          // the file
  std::string prefix;                          // top folder inside the zip (the file stem when saved; arbitrary)
  int64_t format_version = 0;                  // <prefix>/version (0 when absent)
  std::map<std::string, StorageInfo> storages; // referenced storages by key
  const Value& root() const { return tree.root(); }
};

struct TorchLoadOptions {
  Options pickle;                              // limits, object_classes (load_storage is provided)
  bool load_data = true;                       // false: tensors on device Meta (shapes only, no data read)
  uint64_t max_pickle_bytes = uint64_t(1) << 30;
  ZipLimits zip;
};

// Reads `<prefix>/data.pkl` + `<prefix>/data/<key>` storages. Legacy (pre-zip) torch files, truncated zips,
// storages whose declared size does not match their entry, and all pickle violations are Errors.
TorchCheckpoint load_torch_checkpoint(const std::string& path, const TorchLoadOptions& opts = {});
TorchCheckpoint load_torch_checkpoint(const ZipReader& zip, const TorchLoadOptions& opts = {});

}  // namespace ha2g::pickle
