// Restricted pickle interpreter (protocols 0-5, binary opcodes) and the PyTorch zip-checkpoint reader.
// The interpreter is a plain stack machine over an arena of Values; REDUCE/NEWOBJ/BUILD are only
// interpreted for the allowed callables below, so no pickle can run code or reach arbitrary classes.
#include "io/pickle.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>

#include "common/error.h"

namespace ha2g::pickle {

const char* type_name(Type t) {
  switch (t) {
    case Type::None: return "None";
    case Type::Bool: return "bool";
    case Type::Int: return "int";
    case Type::Float: return "float";
    case Type::Str: return "str";
    case Type::Bytes: return "bytes";
    case Type::Tuple: return "tuple";
    case Type::List: return "list";
    case Type::Set: return "set";
    case Type::Dict: return "dict";
    case Type::Object: return "object";
    case Type::Global: return "global";
    case Type::Dtype: return "dtype";
    case Type::Storage: return "storage";
    case Type::Tensor: return "tensor";
  }
  return "?";
}

// ----- Value accessors -----

static std::string what_is(const Value& v) {
  if (v.type == Type::Object || v.type == Type::Global) return std::string(type_name(v.type)) + " " + v.s;
  return type_name(v.type);
}

const std::string& Value::as_str(const std::string& where) const {
  if (type != Type::Str) fail(where, "expected a string, found " + what_is(*this));
  return s;
}

int64_t Value::as_int(const std::string& where) const {
  if (type == Type::Int) return i;
  if (type == Type::Bool) return b ? 1 : 0;
  fail(where, "expected an integer, found " + what_is(*this));
}

double Value::as_number(const std::string& where) const {
  if (type == Type::Float) return f;
  if (type == Type::Int) return double(i);
  if (type == Type::Bool) return b ? 1.0 : 0.0;
  fail(where, "expected a number, found " + what_is(*this));
}

bool Value::as_bool(const std::string& where) const {
  if (type == Type::Bool) return b;
  if (type == Type::Int && (i == 0 || i == 1)) return i == 1;
  fail(where, "expected a bool, found " + what_is(*this));
}

const Value* Value::get(std::string_view key) const {
  if ((type != Type::Dict && type != Type::Object) || !index) return nullptr;
  auto it = index->find("s:" + std::string(key));
  return it == index->end() ? nullptr : entries[it->second].second;
}

const Value& Value::at(std::string_view key, const std::string& where) const {
  const Value* v = get(key);
  if (!v) fail(where, "missing '" + std::string(key) + "'");
  return *v;
}

std::vector<std::string> Value::keys() const {
  std::vector<std::string> out;
  for (const auto& [k, v] : entries)
    if (k->type == Type::Str) out.push_back(k->s);
  return out;
}

Value* Tree::make(Type t) {
  arena_.push_back(std::make_unique<Value>());
  arena_.back()->type = t;
  return arena_.back().get();
}

// ----- allowed globals -----

namespace {

enum Fn : int {
  kNone = 0,
  kOrderedDict,
  kRebuildTensorV2,
  kRebuildTensor,
  kRebuildParameter,
  kNpReconstruct,
  kNpNdarray,
  kNpDtype,
  kNpScalar,
  kCodecsEncode,
  kBytes,
  kCopyregReconstructor,
  kObjectBase,   // builtins.object (only as copyreg._reconstructor's base)
  kStorageType,  // torch.XStorage
  kObjectClass,  // caller-allowed attribute-map class
};

struct StorageType {
  const char* name;
  torch::ScalarType dtype;
};
constexpr StorageType kStorageTypes[] = {
    {"torch.FloatStorage", torch::kFloat32}, {"torch.DoubleStorage", torch::kFloat64},
    {"torch.HalfStorage", torch::kFloat16},  {"torch.BFloat16Storage", torch::kBFloat16},
    {"torch.LongStorage", torch::kInt64},    {"torch.IntStorage", torch::kInt32},
    {"torch.ShortStorage", torch::kInt16},   {"torch.CharStorage", torch::kInt8},
    {"torch.ByteStorage", torch::kUInt8},    {"torch.BoolStorage", torch::kBool},
};

// Python 2 module names that protocol-2 pickles written by Python 3 still use.
std::string canonical_module(const std::string& m) {
  if (m == "__builtin__") return "builtins";
  if (m == "copy_reg") return "copyreg";
  if (m == "numpy._core.multiarray") return "numpy.core.multiarray";
  return m;
}

struct Dt {
  torch::ScalarType type;
  size_t size;
};

// numpy type code ("f4", "<i8", "|b1") → torch dtype; nullopt for anything we do not carry.
std::optional<Dt> numpy_dtype(std::string d, char* order) {
  if (!d.empty() && (d[0] == '<' || d[0] == '>' || d[0] == '|' || d[0] == '=')) {
    if (order) *order = d[0];
    d = d.substr(1);
  }
  static const std::pair<const char*, Dt> table[] = {
      {"f2", {torch::kFloat16, 2}}, {"f4", {torch::kFloat32, 4}}, {"f8", {torch::kFloat64, 8}},
      {"i1", {torch::kInt8, 1}},    {"i2", {torch::kInt16, 2}},   {"i4", {torch::kInt32, 4}},
      {"i8", {torch::kInt64, 8}},   {"u1", {torch::kUInt8, 1}},   {"b1", {torch::kBool, 1}},
  };
  for (const auto& [n, t] : table)
    if (d == n) return t;
  return std::nullopt;
}

class Machine {
 public:
  Machine(std::string_view data, const Options& o)
      : d_(data), o_(o), L_(o.limits), budget_(o.limits.max_bytes ? o.limits.max_bytes : (uint64_t(256) << 20) + 4 * uint64_t(data.size())) {}

  Tree run() {
    while (true) {
      if (pos_ >= d_.size()) err("truncated pickle (no STOP opcode)");
      op_pos_ = pos_;
      const uint8_t op = uint8_t(d_[pos_++]);
      if (op == '.') break;
      step(op);
    }
    if (stack_.empty()) err("STOP with an empty stack");
    tree_.set_root(stack_.back());
    return std::move(tree_);
  }

 private:
  std::string_view d_;
  const Options& o_;
  const Limits& L_;
  size_t pos_ = 0, op_pos_ = 0;
  Tree tree_;
  std::vector<Value*> stack_;
  std::vector<size_t> marks_;
  std::unordered_map<uint64_t, Value*> memo_;
  std::unordered_map<std::string, Value*> storages_;
  uint64_t budget_;  // bytes of work left (Limits::max_bytes)
  // Hash-consing of dictionary keys: equal keys get equal ids, so a tuple's signature is the ids of its
  // items — linear in its length however deeply memoised tuples share subtrees.
  std::unordered_map<const Value*, uint64_t> key_ids_;
  std::unordered_map<std::string, uint64_t> key_intern_;

  [[noreturn]] void err(const std::string& what) const {
    fail(o_.source, "pickle offset " + std::to_string(op_pos_) + ": " + what);
  }

  Value* make(Type t) {
    if (tree_.size() >= L_.max_values) err("more than " + std::to_string(L_.max_values) + " values");
    spend(sizeof(Value) + 16);
    return tree_.make(t);
  }

  // Charges `n` bytes of work; Error once the budget of the whole unpickle is spent.
  void spend(uint64_t n) {
    if (n > budget_)
      err("unpacking needs more memory/work than the budget of " + std::to_string(L_.max_bytes ? L_.max_bytes : budget_total()) +
          " bytes allows (values reused from the memo too often?)");
    budget_ -= n;
  }
  uint64_t budget_total() const { return (uint64_t(256) << 20) + 4 * uint64_t(d_.size()); }

  // --- input ---
  const char* take(uint64_t n) {
    if (n > d_.size() - pos_) err("truncated pickle (need " + std::to_string(n) + " bytes, " + std::to_string(d_.size() - pos_) + " left)");
    const char* p = d_.data() + pos_;
    pos_ += size_t(n);
    return p;
  }
  uint64_t le(int n) {
    const char* p = take(uint64_t(n));
    uint64_t v = 0;
    for (int k = n - 1; k >= 0; --k) v = (v << 8) | uint8_t(p[k]);
    return v;
  }
  std::string_view line() {
    size_t e = d_.find('\n', pos_);
    if (e == std::string_view::npos) err("truncated pickle (unterminated line)");
    std::string_view s = d_.substr(pos_, e - pos_);
    pos_ = e + 1;
    return s;
  }

  // --- stack ---
  void push(Value* v) {
    if (stack_.size() >= L_.max_stack) err("stack deeper than " + std::to_string(L_.max_stack));
    stack_.push_back(v);
  }
  Value* pop() {
    if (stack_.empty() || (!marks_.empty() && stack_.size() <= marks_.back())) err("stack underflow");
    Value* v = stack_.back();
    stack_.pop_back();
    return v;
  }
  Value* top() {
    if (stack_.empty() || (!marks_.empty() && stack_.size() <= marks_.back())) err("stack underflow");
    return stack_.back();
  }
  std::vector<Value*> pop_mark() {
    if (marks_.empty()) err("no MARK on the stack");
    size_t m = marks_.back();
    marks_.pop_back();
    std::vector<Value*> items(stack_.begin() + long(m), stack_.end());
    stack_.resize(m);
    return items;
  }
  void check_container(size_t n) {
    if (n > L_.max_container) err("container with more than " + std::to_string(L_.max_container) + " items");
  }

  // --- values ---
  Value* make_int(int64_t v) {
    Value* x = make(Type::Int);
    x->i = v;
    return x;
  }
  Value* make_str(Type t, std::string_view s) {
    spend(s.size());
    Value* x = make(t);
    x->s = std::string(s);
    return x;
  }
  Value* make_tuple(std::vector<Value*> items) {
    check_container(items.size());
    spend(8 * items.size());
    Value* x = make(Type::Tuple);
    x->items = std::move(items);
    return x;
  }

  // Id of a hashable value: equal (Python ==) keys get the same id.
  uint64_t key_id(const Value* k, size_t depth) {
    auto it = key_ids_.find(k);
    if (it != key_ids_.end()) return it->second;
    std::string sig = key_sig(k, depth);
    spend(sig.size() + 64);
    auto [in, fresh] = key_intern_.emplace(std::move(sig), key_intern_.size());
    (void)fresh;
    key_ids_.emplace(k, in->second);
    return in->second;
  }

  // Python's hash-equality of keys, as a string; Error for unhashable keys (list, dict, set).
  std::string key_sig(const Value* k, size_t depth = 0) {
    if (depth > L_.max_depth) err("dictionary key nested too deeply");
    switch (k->type) {
      case Type::Str: return "s:" + k->s;
      case Type::Bytes: return "b:" + k->s;
      case Type::Int: return "i:" + std::to_string(k->i);
      case Type::Bool: return std::string("i:") + (k->b ? "1" : "0");
      case Type::None: return "n";
      case Type::Float: {
        if (std::isfinite(k->f) && k->f == std::floor(k->f) && std::fabs(k->f) < 9e18) return "i:" + std::to_string(int64_t(k->f));
        char buf[64];
        std::snprintf(buf, sizeof buf, "f:%.17g", k->f);
        return buf;
      }
      case Type::Tuple: {
        std::string s = "t(";
        for (const Value* e : k->items) s += std::to_string(key_id(e, depth + 1)) + ",";
        return s + ")";
      }
      case Type::Global: return "g:" + k->s;
      case Type::Object:
      case Type::Tensor:
      case Type::Dtype:
      case Type::Storage: {
        char buf[32];
        std::snprintf(buf, sizeof buf, "o:%p", static_cast<const void*>(k));
        return buf;
      }
      default: err(std::string("unhashable dictionary key of type ") + type_name(k->type));
    }
  }

  void dict_set(Value* d, Value* k, Value* v) {
    if (!d->index) d->index = std::make_unique<std::unordered_map<std::string, size_t>>();
    std::string sig = key_sig(k);
    spend(sig.size() + 64);
    auto it = d->index->find(sig);
    if (it != d->index->end()) {
      d->entries[it->second].second = v;
      return;
    }
    check_container(d->entries.size() + 1);
    d->index->emplace(std::move(sig), d->entries.size());
    d->entries.push_back({k, v});
  }

  Value* resolve_global(std::string module, const std::string& name) {
    module = canonical_module(module);
    const std::string full = module + "." + name;
    int fn = kNone;
    if (full == "collections.OrderedDict") fn = kOrderedDict;
    else if (full == "torch._utils._rebuild_tensor_v2") fn = kRebuildTensorV2;
    else if (full == "torch._utils._rebuild_tensor") fn = kRebuildTensor;
    else if (full == "torch._utils._rebuild_parameter") fn = kRebuildParameter;
    else if (full == "numpy.core.multiarray._reconstruct") fn = kNpReconstruct;
    else if (full == "numpy.ndarray") fn = kNpNdarray;
    else if (full == "numpy.dtype") fn = kNpDtype;
    else if (full == "numpy.core.multiarray.scalar") fn = kNpScalar;
    else if (full == "_codecs.encode") fn = kCodecsEncode;
    else if (full == "builtins.bytes") fn = kBytes;
    else if (full == "copyreg._reconstructor") fn = kCopyregReconstructor;
    else if (full == "builtins.object") fn = kObjectBase;
    else if (std::find(o_.object_classes.begin(), o_.object_classes.end(), full) != o_.object_classes.end()) fn = kObjectClass;
    else
      for (const auto& st : kStorageTypes)
        if (full == st.name) fn = kStorageType;
    if (fn == kNone)
      err("refused global '" + full + "' (only tensors, numpy arrays, containers and known checkpoint classes are allowed; nothing is executed)");
    Value* g = make_str(Type::Global, full);
    g->fn = fn;
    return g;
  }

  torch::ScalarType storage_dtype(const Value* g) {
    if (g->type == Type::Global)
      for (const auto& st : kStorageTypes)
        if (g->s == st.name) return st.dtype;
    err("persistent id names " + what_is(*g) + " instead of a torch storage type");
  }

  Value* persistent_load(Value* pid) {
    if (pid->type != Type::Tuple || pid->items.size() != 5 || pid->items[0]->type != Type::Str || pid->items[0]->s != "storage")
      err("unsupported persistent id (expected ('storage', type, key, location, numel))");
    StorageRequest rq;
    rq.dtype = storage_dtype(pid->items[1]);
    const Value* key = pid->items[2];
    if (key->type != Type::Str && key->type != Type::Int) err("storage key is not a string");
    rq.key = key->type == Type::Str ? key->s : std::to_string(key->i);
    if (pid->items[3]->type != Type::Str) err("storage location is not a string");
    rq.location = pid->items[3]->s;
    if (pid->items[4]->type != Type::Int || pid->items[4]->i < 0) err("storage size is not a non-negative integer");
    rq.numel = pid->items[4]->i;
    if (rq.numel > L_.max_elements) err("storage '" + rq.key + "' declares " + std::to_string(rq.numel) + " elements");
    auto it = storages_.find(rq.key);
    if (it != storages_.end()) {
      const Value* s = it->second;
      if (s->tensor.scalar_type() != rq.dtype || s->tensor.numel() != rq.numel)
        err("storage '" + rq.key + "' is referenced with two different types or sizes");
      return it->second;
    }
    if (!o_.load_storage) err("persistent id without a storage loader");
    torch::Tensor t = o_.load_storage(rq);
    if (!t.defined() || t.dim() != 1 || t.numel() != rq.numel || t.scalar_type() != rq.dtype)
      err("storage '" + rq.key + "' could not be loaded as " + std::to_string(rq.numel) + " elements");
    Value* v = make_str(Type::Storage, rq.key);
    v->tensor = t;
    v->ref.sizes = {rq.numel};
    storages_.emplace(rq.key, v);
    return v;
  }

  std::vector<int64_t> int_tuple(const Value* v, const char* what) {
    if (v->type != Type::Tuple && v->type != Type::List) err(std::string(what) + " is not a tuple");
    if (v->items.size() > size_t(L_.max_dims)) err(std::string(what) + " has too many dimensions");
    std::vector<int64_t> out;
    for (const Value* e : v->items) {
      if (e->type != Type::Int) err(std::string(what) + " holds a non-integer");
      out.push_back(e->i);
    }
    return out;
  }

  // Element count of `shape`; Error for a negative size or when the product of the non-zero sizes exceeds
  // max_elements (so also for [0, 2^62, 2^62]).
  int64_t checked_numel(const std::vector<int64_t>& shape, const char* what) {
    int64_t nonzero = 1;
    bool empty = false;
    for (int64_t d : shape) {
      if (d < 0) err(std::string("negative ") + what + " dimension");
      if (d == 0) {
        empty = true;
        continue;
      }
      if (nonzero > L_.max_elements / d) err(std::string(what) + " too large (" + shape_str(shape) + ")");
      nonzero *= d;
    }
    return empty ? 0 : nonzero;
  }

  Value* rebuild_tensor(const std::vector<Value*>& a) {
    if (a[0]->type != Type::Storage) err("_rebuild_tensor_v2 without a storage");
    const Value* st = a[0];
    if (a[1]->type != Type::Int) err("tensor storage offset is not an integer");
    const int64_t offset = a[1]->i;
    std::vector<int64_t> size = int_tuple(a[2], "tensor size"), stride = int_tuple(a[3], "tensor stride");
    if (size.size() != stride.size()) err("tensor size and stride differ in length");
    const int64_t n = st->tensor.numel();
    if (offset < 0 || offset > n) err("tensor offset " + std::to_string(offset) + " outside its storage of " + std::to_string(n));
    // Highest element index the view touches, computed without overflow.
    // The product of the non-zero sizes is bounded too: a zero-size dimension must not switch off the
    // check of the others (LibTorch multiplies them all when it computes strides).
    const int64_t numel = checked_numel(size, "tensor");
    __int128 last = offset;
    for (size_t k = 0; k < size.size(); ++k) {
      if (stride[k] < 0) err("negative tensor stride");
      last += __int128(size[k] > 0 ? size[k] - 1 : 0) * stride[k];
    }
    if (numel > 0 && last >= n)
      err("tensor view (offset " + std::to_string(offset) + ", size " + shape_str(size) + ", stride " + shape_str(stride) +
          ") reaches beyond its storage '" + st->s + "' of " + std::to_string(n) + " elements");
    Value* t = make(Type::Tensor);
    t->tensor = numel > 0 ? st->tensor.as_strided(size, stride, offset)
                          : torch::empty(size, st->tensor.options());
    t->ref.storage_key = st->s;
    t->ref.offset = offset;
    t->ref.sizes = size;
    t->ref.strides = stride;
    return t;
  }

  // The numpy array `a` receives its state (version, shape, dtype, is_fortran, data).
  void build_array(Value* a, const Value* state) {
    if (state->type != Type::Tuple || (state->items.size() != 5 && state->items.size() != 4)) err("unsupported numpy array state");
    const auto& it = state->items;
    const size_t o = it.size() == 5 ? 1 : 0;
    std::vector<int64_t> shape = int_tuple(it[o], "array shape");
    const Value* dt = it[o + 1];
    if (dt->type != Type::Dtype) err("numpy array state without a dtype");
    char order = dt->s.empty() ? '<' : dt->s[0];
    auto t = numpy_dtype(dt->s, &order);
    if (!t) err("unsupported numpy dtype '" + dt->s + "'");
    const bool fortran = it[o + 2]->type == Type::Bool && it[o + 2]->b;
    const Value* data = it[o + 3];
    if (data->type != Type::Bytes && data->type != Type::Str) err("numpy array data is not bytes (object arrays are not supported)");
    const int64_t numel = checked_numel(shape, "numpy array");
    if (uint64_t(numel) * t->size != data->s.size())
      err("numpy array of shape " + shape_str(shape) + " needs " + std::to_string(uint64_t(numel) * t->size) + " bytes, data has " +
          std::to_string(data->s.size()));
    spend(data->s.size());
    std::vector<int64_t> phys = shape;
    if (fortran) std::reverse(phys.begin(), phys.end());
    torch::Tensor x = torch::empty(phys, torch::TensorOptions().dtype(t->type));
    if (numel > 0) std::memcpy(x.data_ptr(), data->s.data(), data->s.size());
    if (order == '>' && t->size > 1) {
      auto* p = static_cast<unsigned char*>(x.data_ptr());
      for (int64_t e = 0; e < numel; ++e) std::reverse(p + e * int64_t(t->size), p + (e + 1) * int64_t(t->size));
    }
    if (fortran && phys.size() > 1) {
      std::vector<int64_t> perm(phys.size());
      for (size_t k = 0; k < perm.size(); ++k) perm[k] = int64_t(perm.size() - 1 - k);
      x = x.permute(perm).contiguous();
    }
    a->tensor = x;
    a->ref.sizes = shape;
    a->pending = false;
  }

  // latin-1 bytes from the str produced by _codecs.encode(str, 'latin1'): UTF-8 code points ≤ U+00FF.
  std::string latin1(const std::string& s) {
    spend(s.size());
    std::string out;
    out.reserve(s.size());
    for (size_t k = 0; k < s.size();) {
      unsigned char c = uint8_t(s[k]);
      if (c < 0x80) {
        out.push_back(char(c));
        ++k;
      } else if ((c & 0xE0) == 0xC0 && k + 1 < s.size() && (uint8_t(s[k + 1]) & 0xC0) == 0x80) {
        unsigned cp = ((c & 0x1Fu) << 6) | (uint8_t(s[k + 1]) & 0x3Fu);
        if (cp > 0xFF) err("_codecs.encode: character beyond latin-1");
        out.push_back(char(cp));
        k += 2;
      } else {
        err("_codecs.encode: character beyond latin-1");
      }
    }
    return out;
  }

  Value* call(Value* fn, Value* args) {
    if (fn->type != Type::Global) err("REDUCE on " + what_is(*fn) + " (only allowed globals can be called)");
    if (args->type != Type::Tuple) err("REDUCE arguments are not a tuple");
    const auto& a = args->items;
    switch (fn->fn) {
      case kOrderedDict: {
        Value* d = make(Type::Dict);
        d->ordered = true;
        if (a.size() == 1 && (a[0]->type == Type::List || a[0]->type == Type::Tuple)) {
          for (Value* p : a[0]->items) {
            if ((p->type != Type::List && p->type != Type::Tuple) || p->items.size() != 2) err("OrderedDict item is not a pair");
            dict_set(d, p->items[0], p->items[1]);
          }
        } else if (!a.empty()) {
          err("unsupported OrderedDict arguments");
        }
        return d;
      }
      case kRebuildTensorV2:
        if (a.size() != 6 && a.size() != 7) err("_rebuild_tensor_v2 expects 6 or 7 arguments");
        return rebuild_tensor(a);
      case kRebuildTensor:
        if (a.size() != 4) err("_rebuild_tensor expects 4 arguments");
        return rebuild_tensor(a);
      case kRebuildParameter:
        if (a.size() != 3 || a[0]->type != Type::Tensor) err("unsupported _rebuild_parameter arguments");
        return a[0];
      case kNpReconstruct: {
        if (a.size() != 3 || a[0]->type != Type::Global || a[0]->fn != kNpNdarray) err("unsupported numpy _reconstruct arguments");
        Value* t = make(Type::Tensor);
        t->numpy = true;
        t->pending = true;
        return t;
      }
      case kNpDtype: {
        if (a.empty() || a[0]->type != Type::Str) err("unsupported numpy.dtype arguments");
        char order = '<';
        if (!numpy_dtype(a[0]->s, &order)) err("unsupported numpy dtype '" + a[0]->s + "'");
        Value* d = make_str(Type::Dtype, a[0]->s);
        return d;
      }
      case kNpScalar: {
        if (a.size() != 2 || a[0]->type != Type::Dtype || (a[1]->type != Type::Bytes && a[1]->type != Type::Str))
          err("unsupported numpy scalar arguments");
        char order = '<';
        auto t = numpy_dtype(a[0]->s, &order);
        if (!t || a[1]->s.size() != t->size) err("numpy scalar of unexpected size");
        torch::Tensor x = torch::empty({1}, torch::TensorOptions().dtype(t->type));
        std::memcpy(x.data_ptr(), a[1]->s.data(), t->size);
        if (order == '>') std::reverse(static_cast<char*>(x.data_ptr()), static_cast<char*>(x.data_ptr()) + t->size);
        if (t->type == torch::kBool) {
          Value* v = make(Type::Bool);
          v->b = x.item<bool>();
          return v;
        }
        if (torch::isFloatingType(t->type)) {
          Value* v = make(Type::Float);
          v->f = x.to(torch::kFloat64).item<double>();
          return v;
        }
        return make_int(x.to(torch::kInt64).item<int64_t>());
      }
      case kCodecsEncode: {
        if (a.size() != 2 || a[0]->type != Type::Str || a[1]->type != Type::Str) err("unsupported _codecs.encode arguments");
        const std::string& enc = a[1]->s;
        if (enc == "latin1" || enc == "latin-1" || enc == "iso-8859-1") return make_str(Type::Bytes, latin1(a[0]->s));
        if (enc == "utf-8" || enc == "utf8") return make_str(Type::Bytes, a[0]->s);
        err("_codecs.encode with unsupported encoding '" + enc + "'");
      }
      case kBytes:
        if (a.empty()) return make_str(Type::Bytes, "");
        if (a.size() == 1 && a[0]->type == Type::Bytes) return a[0];
        err("unsupported bytes() arguments");
      case kCopyregReconstructor: {
        if (a.size() != 3 || a[0]->type != Type::Global || a[0]->fn != kObjectClass || a[1]->type != Type::Global ||
            a[1]->fn != kObjectBase || a[2]->type != Type::None)
          err("unsupported copyreg._reconstructor arguments");
        return make_str(Type::Object, a[0]->s);
      }
      case kObjectClass:
        if (!a.empty()) err("calling '" + fn->s + "' with arguments is not supported");
        return make_str(Type::Object, fn->s);
      default: err("calling '" + fn->s + "' is not allowed");
    }
  }

  Value* newobj(Value* cls, Value* args) {
    if (cls->type != Type::Global) err("NEWOBJ on " + what_is(*cls));
    if (args->type != Type::Tuple) err("NEWOBJ arguments are not a tuple");
    if (cls->fn == kObjectClass) {
      if (!args->items.empty()) err("creating '" + cls->s + "' with arguments is not supported");
      return make_str(Type::Object, cls->s);
    }
    if (cls->fn == kOrderedDict) return call(cls, args);
    err("creating '" + cls->s + "' is not allowed");
  }

  void build(Value* obj, Value* state) {
    switch (obj->type) {
      case Type::Object: {
        auto add = [&](const Value* d) {
          if (d->type == Type::None) return;
          if (d->type != Type::Dict) err("object state is not a dict");
          for (const auto& [k, v] : d->entries) {
            if (k->type != Type::Str) err("object attribute name is not a string");
            dict_set(obj, k, v);
          }
        };
        if (state->type == Type::Tuple && state->items.size() == 2) {
          add(state->items[0]);
          add(state->items[1]);
        } else {
          add(state);
        }
        return;
      }
      case Type::Dict:
        obj->state = state;  // e.g. a state dict's _metadata (module versions): kept, not interpreted
        return;
      case Type::Tensor:
        if (obj->pending) return build_array(obj, state);
        err("BUILD on a tensor is not supported");
      case Type::Dtype: {
        if (state->type != Type::Tuple || state->items.size() < 2 || state->items[1]->type != Type::Str) err("unsupported numpy dtype state");
        for (size_t k = 2; k < std::min<size_t>(state->items.size(), 5); ++k)
          if (state->items[k]->type != Type::None) err("structured or sub-array numpy dtypes are not supported");
        const std::string& bo = state->items[1]->s;
        if (bo.size() != 1 || std::string("<>|=").find(bo[0]) == std::string::npos) err("unsupported numpy byte order '" + bo + "'");
        std::string base = obj->s;
        if (!base.empty() && std::string("<>|=").find(base[0]) != std::string::npos) base = base.substr(1);
        obj->s = (bo[0] == '=' ? std::string("<") : bo) + base;
        return;
      }
      default: err(std::string("BUILD on ") + what_is(*obj) + " is not allowed");
    }
  }

  void memo_put(uint64_t k) {
    if (stack_.empty()) err("PUT with an empty stack");
    if (!memo_.count(k)) {
      if (memo_.size() >= L_.max_memo) err("memo larger than " + std::to_string(L_.max_memo));
      spend(48);
    }
    memo_[k] = stack_.back();
  }
  Value* memo_get(uint64_t k) {
    auto it = memo_.find(k);
    if (it == memo_.end()) err("memo key " + std::to_string(k) + " not defined");
    return it->second;
  }

  Value* parse_int_line(std::string_view s, bool is_long) {
    if (is_long && !s.empty() && s.back() == 'L') s.remove_suffix(1);
    if (!is_long && s == "00") {
      Value* v = make(Type::Bool);
      return v;
    }
    if (!is_long && s == "01") {
      Value* v = make(Type::Bool);
      v->b = true;
      return v;
    }
    int64_t x = 0;
    auto r = std::from_chars(s.data(), s.data() + s.size(), x);
    if (r.ec != std::errc() || r.ptr != s.data() + s.size()) err("bad or out-of-range integer literal");
    return make_int(x);
  }

  Value* long_bytes(uint64_t n) {
    if (n > 8) {
      // Accept only redundant sign-extension bytes beyond 8.
      const char* p = take(n);
      const unsigned char ext = (uint8_t(p[7]) & 0x80) ? 0xFF : 0x00;
      for (uint64_t k = 8; k < n; ++k)
        if (uint8_t(p[k]) != ext) err("integer does not fit in 64 bits");
      pos_ -= size_t(n);
      int64_t v = int64_t(le(8));
      pos_ += size_t(n - 8);
      return make_int(v);
    }
    if (n == 0) return make_int(0);
    uint64_t u = le(int(n));
    if (n < 8 && (u >> (8 * n - 1)) & 1) u |= ~uint64_t(0) << (8 * n);  // sign-extend
    return make_int(int64_t(u));
  }

  void step(uint8_t op) {
    switch (op) {
      case 0x80: {  // PROTO
        uint64_t v = le(1);
        if (v > 5) err("unsupported pickle protocol " + std::to_string(v));
        return;
      }
      case 0x95: {  // FRAME: only a length hint
        uint64_t n = le(8);
        if (n > d_.size() - pos_) err("frame beyond the end of the pickle");
        return;
      }
      case '(':
        if (marks_.size() >= L_.max_marks) err("more than " + std::to_string(L_.max_marks) + " nested MARKs");
        marks_.push_back(stack_.size());
        return;
      case '0': pop(); return;
      case '1': pop_mark(); return;
      case '2': push(top()); return;
      case 'N': push(make(Type::None)); return;
      case 0x88:
      case 0x89: {
        Value* v = make(Type::Bool);
        v->b = op == 0x88;
        push(v);
        return;
      }
      case 'I': push(parse_int_line(line(), false)); return;
      case 'L': push(parse_int_line(line(), true)); return;
      case 'J': push(make_int(int32_t(uint32_t(le(4))))); return;
      case 'K': push(make_int(int64_t(le(1)))); return;
      case 'M': push(make_int(int64_t(le(2)))); return;
      case 0x8a: push(long_bytes(le(1))); return;
      case 0x8b: push(long_bytes(le(4))); return;
      case 'F': {
        std::string s(line());
        double x = 0;
        auto r = std::from_chars(s.data(), s.data() + s.size(), x);
        if (r.ec != std::errc() || r.ptr != s.data() + s.size()) err("bad float literal");
        Value* v = make(Type::Float);
        v->f = x;
        push(v);
        return;
      }
      case 'G': {
        const char* p = take(8);
        uint64_t u = 0;
        for (int k = 0; k < 8; ++k) u = (u << 8) | uint8_t(p[k]);  // big-endian
        Value* v = make(Type::Float);
        std::memcpy(&v->f, &u, 8);
        push(v);
        return;
      }
      case 'X': { uint64_t n = le(4); push(make_str(Type::Str, std::string_view(take(n), n))); return; }
      case 0x8c: { uint64_t n = le(1); push(make_str(Type::Str, std::string_view(take(n), n))); return; }
      case 0x8d: { uint64_t n = le(8); push(make_str(Type::Str, std::string_view(take(n), n))); return; }
      case 'T': {
        int64_t n = int32_t(uint32_t(le(4)));
        if (n < 0) err("negative string length");
        push(make_str(Type::Str, std::string_view(take(uint64_t(n)), size_t(n))));
        return;
      }
      case 'U': { uint64_t n = le(1); push(make_str(Type::Str, std::string_view(take(n), n))); return; }
      case 'B': { uint64_t n = le(4); push(make_str(Type::Bytes, std::string_view(take(n), n))); return; }
      case 'C': { uint64_t n = le(1); push(make_str(Type::Bytes, std::string_view(take(n), n))); return; }
      case 0x8e:
      case 0x96: { uint64_t n = le(8); push(make_str(Type::Bytes, std::string_view(take(n), n))); return; }
      case ')': push(make_tuple({})); return;
      case 't': push(make_tuple(pop_mark())); return;
      case 0x85: { Value* a = pop(); push(make_tuple({a})); return; }
      case 0x86: { Value* b = pop(); Value* a = pop(); push(make_tuple({a, b})); return; }
      case 0x87: { Value* c = pop(); Value* b = pop(); Value* a = pop(); push(make_tuple({a, b, c})); return; }
      case ']': push(make(Type::List)); return;
      case 'l': {
        auto items = pop_mark();
        check_container(items.size());
        spend(8 * items.size());
        Value* l = make(Type::List);
        l->items = std::move(items);
        push(l);
        return;
      }
      case 'a': {
        Value* v = pop();
        Value* l = top();
        if (l->type != Type::List) err("APPEND to " + what_is(*l));
        check_container(l->items.size() + 1);
        spend(8);
        l->items.push_back(v);
        return;
      }
      case 'e': {
        auto items = pop_mark();
        Value* l = top();
        if (l->type != Type::List) err("APPENDS to " + what_is(*l));
        check_container(l->items.size() + items.size());
        spend(8 * items.size());
        l->items.insert(l->items.end(), items.begin(), items.end());
        return;
      }
      case '}': push(make(Type::Dict)); return;
      case 'd': {
        auto items = pop_mark();
        if (items.size() % 2) err("DICT with an odd number of items");
        Value* d = make(Type::Dict);
        for (size_t k = 0; k < items.size(); k += 2) dict_set(d, items[k], items[k + 1]);
        push(d);
        return;
      }
      case 's': {
        Value* v = pop();
        Value* k = pop();
        Value* d = top();
        if (d->type != Type::Dict) err("SETITEM on " + what_is(*d));
        dict_set(d, k, v);
        return;
      }
      case 'u': {
        auto items = pop_mark();
        if (items.size() % 2) err("SETITEMS with an odd number of items");
        Value* d = top();
        if (d->type != Type::Dict) err("SETITEMS on " + what_is(*d));
        for (size_t k = 0; k < items.size(); k += 2) dict_set(d, items[k], items[k + 1]);
        return;
      }
      case 0x8f: push(make(Type::Set)); return;
      case 0x90: {
        auto items = pop_mark();
        Value* s = top();
        if (s->type != Type::Set) err("ADDITEMS on " + what_is(*s));
        check_container(s->items.size() + items.size());
        spend(8 * items.size());
        s->items.insert(s->items.end(), items.begin(), items.end());
        return;
      }
      case 0x91: {
        auto items = pop_mark();
        check_container(items.size());
        spend(8 * items.size());
        Value* s = make(Type::Set);
        s->items = std::move(items);
        push(s);
        return;
      }
      case 'p': {
        std::string_view s = line();
        uint64_t k = 0;
        auto r = std::from_chars(s.data(), s.data() + s.size(), k);
        if (r.ec != std::errc() || r.ptr != s.data() + s.size()) err("bad PUT index");
        memo_put(k);
        return;
      }
      case 'q': memo_put(le(1)); return;
      case 'r': memo_put(le(4)); return;
      case 0x94: memo_put(memo_.size()); return;
      case 'g': {
        std::string_view s = line();
        uint64_t k = 0;
        auto r = std::from_chars(s.data(), s.data() + s.size(), k);
        if (r.ec != std::errc() || r.ptr != s.data() + s.size()) err("bad GET index");
        push(memo_get(k));
        return;
      }
      case 'h': push(memo_get(le(1))); return;
      case 'j': push(memo_get(le(4))); return;
      case 'c': {
        std::string module(line());
        std::string name(line());
        push(resolve_global(module, name));
        return;
      }
      case 0x93: {
        Value* name = pop();
        Value* module = pop();
        if (module->type != Type::Str || name->type != Type::Str) err("STACK_GLOBAL needs two strings");
        push(resolve_global(module->s, name->s));
        return;
      }
      case 'Q': push(persistent_load(pop())); return;
      case 'R': {
        Value* args = pop();
        Value* fn = pop();
        push(call(fn, args));
        return;
      }
      case 0x81: {
        Value* args = pop();
        Value* cls = pop();
        push(newobj(cls, args));
        return;
      }
      case 0x92: {
        Value* kwargs = pop();
        Value* args = pop();
        Value* cls = pop();
        if (kwargs->type != Type::Dict || !kwargs->entries.empty()) err("NEWOBJ_EX with keyword arguments is not supported");
        push(newobj(cls, args));
        return;
      }
      case 'b': {
        Value* state = pop();
        build(top(), state);
        return;
      }
      case 'P': err("text persistent ids (PERSID) are not supported");
      case 'S': err("protocol-0 STRING literals are not supported");
      case 'V': err("protocol-0 UNICODE literals are not supported");
      case 'i': err("INST (protocol-0 object creation) is not allowed");
      case 'o': err("OBJ (protocol-1 object creation) is not allowed");
      case 0x82:
      case 0x83:
      case 0x84: err("copyreg extension codes (EXT1/2/4) are not allowed");
      case 0x97:
      case 0x98: err("out-of-band buffers (protocol 5) are not supported");
      default: {
        char buf[8];
        std::snprintf(buf, sizeof buf, "0x%02x", op);
        err(std::string("unknown pickle opcode ") + buf);
      }
    }
  }
};

struct JsonBudget {
  uint64_t left, total;
  void spend(uint64_t n) {
    if (n > left)
      fail("pickle", "value expands to more than " + std::to_string(total) +
                         " bytes of JSON (a shared value is repeated at every use)");
    left -= n;
  }
};

nlohmann::json to_json_rec(const Value& v, size_t depth, size_t max_depth, JsonBudget& bud) {
  if (depth > max_depth) fail("pickle", "value nested deeper than " + std::to_string(max_depth));
  bud.spend(16 + v.s.size());
  switch (v.type) {
    case Type::None: return nullptr;
    case Type::Bool: return v.b;
    case Type::Int: return v.i;
    case Type::Float: return std::isfinite(v.f) ? nlohmann::json(v.f) : nlohmann::json(std::to_string(v.f));
    case Type::Str: return v.s;
    case Type::Bytes: return {{"bytes", v.s.size()}};
    case Type::Tuple:
    case Type::List:
    case Type::Set: {
      auto a = nlohmann::json::array();
      for (const Value* e : v.items) a.push_back(to_json_rec(*e, depth + 1, max_depth, bud));
      return a;
    }
    case Type::Dict:
    case Type::Object: {
      auto o = nlohmann::json::object();
      for (const auto& [k, e] : v.entries) {
        std::string key;
        if (k->type == Type::Str) key = k->s;
        else if (k->type == Type::Int) key = std::to_string(k->i);
        else if (k->type == Type::Bool) key = k->b ? "True" : "False";
        else key = std::string("<") + type_name(k->type) + ">";
        bud.spend(key.size());
        o[key] = to_json_rec(*e, depth + 1, max_depth, bud);
      }
      return o;
    }
    case Type::Global: return {{"global", v.s}};
    case Type::Dtype: return {{"dtype", v.s}};
    case Type::Storage: return {{"storage", v.s}};
    case Type::Tensor: {
      std::vector<int64_t> shape = v.tensor.defined() ? v.tensor.sizes().vec() : v.ref.sizes;
      return {{v.numpy ? "array" : "tensor", v.tensor.defined() ? c10::toString(v.tensor.scalar_type()) : "?"}, {"shape", shape}};
    }
  }
  return nullptr;
}

}  // namespace

Tree unpickle(std::string_view data, const Options& opts) {
  Machine m(data, opts);
  return m.run();
}

nlohmann::json to_json(const Value& v, size_t max_depth, uint64_t max_bytes) {
  JsonBudget bud{max_bytes, max_bytes};
  return to_json_rec(v, 0, max_depth, bud);
}

std::string describe(const Value& v) {
  switch (v.type) {
    case Type::Tuple:
    case Type::List:
    case Type::Set: return std::string(type_name(v.type)) + " of " + std::to_string(v.items.size());
    case Type::Dict: return std::string(v.ordered ? "OrderedDict" : "dict") + " of " + std::to_string(v.entries.size());
    case Type::Object: return v.s + " with " + std::to_string(v.entries.size()) + " attributes";
    case Type::Tensor:
      return std::string(v.numpy ? "numpy array " : "tensor ") + (v.tensor.defined() ? c10::toString(v.tensor.scalar_type()) : "?") + " " +
             shape_str(v.tensor.defined() ? v.tensor.sizes().vec() : v.ref.sizes);
    case Type::Str: return "'" + (v.s.size() > 60 ? v.s.substr(0, 57) + "..." : v.s) + "'";
    case Type::Int: return std::to_string(v.i);
    case Type::Float: {
      char buf[40];
      std::snprintf(buf, sizeof buf, "%.9g", v.f);
      return buf;
    }
    case Type::Bool: return v.b ? "True" : "False";
    case Type::None: return "None";
    case Type::Bytes: return "bytes of " + std::to_string(v.s.size());
    default: return std::string(type_name(v.type)) + " " + v.s;
  }
}

// ----- PyTorch zip checkpoints -----

namespace {

size_t element_size(torch::ScalarType t) { return c10::elementSize(t); }

bool looks_like_legacy_torch(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  char head[2] = {0, 0};
  f.read(head, 2);
  return f.gcount() == 2 && uint8_t(head[0]) == 0x80 && uint8_t(head[1]) <= 5;
}

}  // namespace

TorchCheckpoint load_torch_checkpoint(const ZipReader& zip, const TorchLoadOptions& opts) {
  const std::string& src = zip.source();
  TorchCheckpoint ck;
  ck.source = src;
  // The top folder is whatever name the file had when saved: find the one "<prefix>/data.pkl".
  const ZipEntry* pkl = nullptr;
  for (const auto& e : zip.entries()) {
    const std::string& n = e.name;
    size_t slash = n.find('/');
    if (slash == std::string::npos || slash == 0 || n.compare(slash, std::string::npos, "/data.pkl") != 0) continue;
    if (pkl) fail(src, "more than one data.pkl ('" + pkl->name + "', '" + n + "'): not a single torch.save archive");
    pkl = &e;
  }
  if (!pkl) fail(src, "no <folder>/data.pkl inside the ZIP archive: not a PyTorch checkpoint");
  ck.prefix = pkl->name.substr(0, pkl->name.find('/'));
  const std::string pre = ck.prefix + "/";

  for (const char* vname : {"version", ".data/version"}) {
    if (const ZipEntry* v = zip.find(pre + vname)) {
      std::string s = zip.read(*v, 64);
      while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
      int64_t ver = 0;
      auto r = std::from_chars(s.data(), s.data() + s.size(), ver);
      if (r.ec != std::errc() || r.ptr != s.data() + s.size()) fail(src, "unreadable " + v->name);
      if (ver < 1 || ver > 3) fail(src, "unsupported PyTorch archive format version " + std::to_string(ver));
      ck.format_version = ver;
      break;
    }
  }
  if (const ZipEntry* bo = zip.find(pre + "byteorder")) {
    std::string s = zip.read(*bo, 64);
    if (s != "little") fail(src, "byte order '" + s + "' is not supported (only little-endian checkpoints)");
  }

  std::string data = zip.read(*pkl, opts.max_pickle_bytes);
  Options po = opts.pickle;
  if (po.source.empty()) po.source = src + ": " + pkl->name;
  const bool load = opts.load_data;
  auto& storages = ck.storages;
  po.load_storage = [&](const StorageRequest& rq) -> torch::Tensor {
    const std::string name = pre + "data/" + rq.key;
    const ZipEntry* e = zip.find(name);
    if (!e) fail(src, "storage '" + rq.key + "' is missing (no entry " + name + ")");
    const uint64_t bytes = uint64_t(rq.numel) * element_size(rq.dtype);
    if (e->size != bytes)
      fail(src, "storage '" + rq.key + "' declares " + std::to_string(rq.numel) + " " + c10::toString(rq.dtype) + " elements (" +
                    std::to_string(bytes) + " bytes) but " + name + " has " + std::to_string(e->size) + " bytes");
    storages[rq.key] = {rq.dtype, rq.numel, rq.location};
    if (!load) return torch::empty({rq.numel}, torch::TensorOptions().dtype(rq.dtype).device(torch::kMeta));
    // The bytes are read first (memory grows as a deflated entry really inflates) and the tensor then
    // takes the buffer over: nothing is allocated at a declared size before its data has arrived.
    auto* buf = new std::string(zip.read(*e, bytes));
    return torch::from_blob(
        buf->data(), {rq.numel}, [buf](void*) { delete buf; }, torch::TensorOptions().dtype(rq.dtype));
  };
  ck.tree = unpickle(data, po);
  return ck;
}

TorchCheckpoint load_torch_checkpoint(const std::string& path, const TorchLoadOptions& opts) {
  std::optional<ZipReader> zip;
  try {
    zip.emplace(ZipReader::open(path, opts.zip));
  } catch (const Error&) {
    if (looks_like_legacy_torch(path))
      fail(path, "legacy (pre-1.6, non-zip) PyTorch serialization is not supported; re-save it with a current torch.save");
    throw;
  }
  return load_torch_checkpoint(*zip, opts);
}

}  // namespace ha2g::pickle
