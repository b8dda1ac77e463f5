// Published checkpoint reader (see published.h): walks the generic pickle tree of the .bin.
#include "convert/published.h"

#include <algorithm>
#include <sstream>

#include "common/error.h"

namespace ha2g::convert {
namespace pk = ha2g::pickle;

std::vector<std::string> published_object_classes() {
  // The training scripts pickle their argparse/configargparse Namespace and two Vocab objects (the class
  // lives in model/vocab.py of the official code, of Trimodal and of DiffGesture alike).
  return {"argparse.Namespace", "configargparse.Namespace", "model.vocab.Vocab"};
}

namespace {

PublishedVocab read_vocab(const pk::Value& v, const std::string& where) {
  PublishedVocab out;
  if (v.is(pk::Type::None)) return out;
  if (!v.is(pk::Type::Object)) fail(where, "expected a Vocab object, found " + pk::describe(v));
  out.present = true;
  if (const pk::Value* n = v.get("name"); n && n->is(pk::Type::Str)) out.name = n->s;
  out.n_words = v.at("n_words", where).as_int(where + ".n_words");
  if (out.n_words < 0 || out.n_words > (int64_t(1) << 26)) fail(where, "implausible n_words " + std::to_string(out.n_words));
  // n_words sizes the index2word table built below: it must be backed by what the file holds (its
  // dictionaries, or an embedding matrix with that many rows), not just by one integer.
  {
    size_t listed = 0;
    for (const char* k : {"word2index", "index2word"})
      if (const pk::Value* d = v.get(k); d && d->is(pk::Type::Dict)) listed = std::max(listed, d->entries.size());
    int64_t rows = 0;
    if (const pk::Value* e = v.get("word_embedding_weights"); e && e->is(pk::Type::Tensor) && e->tensor.defined() && e->tensor.dim() == 2)
      rows = e->tensor.size(0);
    if (out.n_words > int64_t(listed) + 4 && out.n_words > rows)
      fail(where, "n_words " + std::to_string(out.n_words) + " but the vocabulary lists only " + std::to_string(listed) +
                      " words (and no embedding matrix of that many rows)");
  }
  if (const pk::Value* w2i = v.get("word2index")) {
    if (!w2i->is(pk::Type::Dict)) fail(where, "word2index is not a dict");
    for (const auto& [k, idx] : w2i->entries) {
      const std::string& word = k->as_str(where + ".word2index key");
      int64_t i = idx->as_int(where + ".word2index['" + word + "']");
      if (i < 0 || i >= out.n_words) fail(where, "word2index['" + word + "'] = " + std::to_string(i) + " outside 0.." + std::to_string(out.n_words - 1));
      out.word2index[word] = i;
    }
  }
  out.index2word.assign(size_t(out.n_words), "");
  if (const pk::Value* i2w = v.get("index2word")) {
    if (!i2w->is(pk::Type::Dict)) fail(where, "index2word is not a dict");
    for (const auto& [k, word] : i2w->entries) {
      int64_t i = k->as_int(where + ".index2word key");
      // Entries beyond n_words can exist (a vocabulary trimmed after indexing); they have no embedding row.
      if (i >= 0 && i < out.n_words) out.index2word[size_t(i)] = word->as_str(where + ".index2word[" + std::to_string(i) + "]");
    }
  } else {
    for (const auto& [w, i] : out.word2index) out.index2word[size_t(i)] = w;
  }
  if (const pk::Value* e = v.get("word_embedding_weights"); e && e->is(pk::Type::Tensor)) out.word_embedding_weights = e->tensor;
  return out;
}

// Two tensors alias each other when they are the same view (storage, offset, sizes, strides, dtype) —
// as a key, so a state dict of n tensors is checked in O(n log n), not O(n²).
std::string view_key(const pk::TensorRef& r, const torch::Tensor& t) {
  if (r.storage_key.empty()) return "";
  std::string k = r.storage_key + '\0' + std::to_string(r.offset) + '\0' + c10::toString(t.scalar_type());
  for (int64_t x : r.sizes) k += ',' + std::to_string(x);
  k += '/';
  for (int64_t x : r.strides) k += ',' + std::to_string(x);
  return k;
}

// The model state dicts we import must hold only tensors (checked strictly by the caller); any other "*_dict"
// (e.g. an optimizer state with nested dicts) is just listed.
bool is_state_dict(const std::string& key, const pk::Value& v) {
  if (key.rfind("gen_dict", 0) == 0 || key == "audio_dict" || key == "text_dict" || key == "dis_dict") return true;
  if (key.size() <= 5 || key.compare(key.size() - 5, 5, "_dict") != 0) return false;
  for (const auto& [k, t] : v.entries)
    if (!k->is(pk::Type::Str) || !t->is(pk::Type::Tensor) || t->numpy) return false;
  return true;
}

}  // namespace

PublishedCheckpoint read_published_checkpoint(const std::string& path, bool load_data) {
  pk::TorchLoadOptions lo;
  lo.load_data = load_data;
  lo.pickle.object_classes = published_object_classes();
  pk::TorchCheckpoint tc = pk::load_torch_checkpoint(path, lo);
  PublishedCheckpoint ck;
  ck.source = path;
  ck.prefix = tc.prefix;
  ck.has_data = load_data;
  const pk::Value& root = tc.root();
  if (!root.is(pk::Type::Dict)) fail(path, "the checkpoint's top level is a " + pk::describe(root) + ", not a dict");

  for (const auto& [kv, v] : root.entries) {
    if (!kv->is(pk::Type::Str)) fail(path, "top-level key that is not a string");
    const std::string& key = kv->s;
    const std::string where = path + ": " + key;
    if (key == "args") {
      // The published args are a few hundred hyper-parameters (a few KiB of JSON); 1 MiB bounds a shared
      // value repeated at every use to well under a second (16 MiB ran past fuzz_checkpoint's -timeout=10).
      ck.args = pk::to_json(*v, 64, uint64_t(1) << 20);
    } else if (key == "epoch") {
      ck.epoch = v->as_int(where);
    } else if (key == "pose_dim") {
      ck.pose_dim = v->as_int(where);
    } else if (key == "lang_model") {
      ck.lang = read_vocab(*v, where);
    } else if (key == "speaker_model") {
      ck.speaker = read_vocab(*v, where);
    } else if (v->is(pk::Type::Dict) && is_state_dict(key, *v)) {
      auto& sd = ck.state_dicts[key];
      std::map<std::string, std::string> seen;  // view key → first tensor name with that view
      for (const auto& [nk, t] : v->entries) {
        const std::string& name = nk->as_str(where + " key");
        if (!t->is(pk::Type::Tensor) || t->numpy || t->pending) fail(where, "'" + name + "' is " + pk::describe(*t) + ", not a tensor");
        const std::string full = key + "." + name;
        const std::string vk = view_key(t->ref, t->tensor);
        if (!vk.empty()) {
          auto [it, fresh] = seen.emplace(vk, name);
          if (!fresh) ck.aliases[full] = key + "." + it->second;
        }
        ck.refs[full] = t->ref;
        sd.push_back({name, t->tensor});
      }
    } else {
      ck.other_keys.push_back(key);
    }
  }
  return ck;
}

std::string describe_published(const PublishedCheckpoint& ck, bool list_tensors) {
  std::ostringstream o;
  o << ck.source << ": PyTorch zip checkpoint (top folder '" << ck.prefix << "')\n";
  o << "  epoch " << ck.epoch << ", pose_dim " << ck.pose_dim << "\n";
  auto vocab = [&](const char* what, const PublishedVocab& v) {
    if (!v.present) {
      o << "  " << what << ": none\n";
      return;
    }
    o << "  " << what << ": Vocab '" << v.name << "', " << v.n_words << " entries";
    if (v.word_embedding_weights.defined()) o << ", word_embedding_weights " << shape_str(v.word_embedding_weights.sizes().vec());
    o << "; first:";
    int shown = 0;
    for (size_t i = 0; i < v.index2word.size() && shown < 8; ++i, ++shown) o << " " << i << "=" << (v.index2word[i].empty() ? "-" : v.index2word[i]);
    o << "\n";
  };
  vocab("lang_model", ck.lang);
  vocab("speaker_model", ck.speaker);
  if (!ck.args.empty()) {
    o << "  args:";
    for (const auto& [k, v] : ck.args.items()) {
      std::string s = v.dump();
      if (s.size() > 60) s = s.substr(0, 57) + "...";
      o << " " << k << "=" << s;
    }
    o << "\n";
  }
  for (const auto& [name, sd] : ck.state_dicts) {
    int64_t params = 0;
    int aliases = 0;
    for (const auto& [k, t] : sd) {
      if (ck.aliases.count(name + "." + k)) ++aliases;
      else params += t.numel();
    }
    o << "  " << name << ": " << sd.size() << " tensors (" << aliases << " aliases), " << params << " values\n";
    if (list_tensors)
      for (const auto& [k, t] : sd) {
        o << "    " << k << " " << c10::toString(t.scalar_type()) << " " << shape_str(t.sizes().vec());
        auto it = ck.aliases.find(name + "." + k);
        if (it != ck.aliases.end()) o << "  = " << it->second.substr(name.size() + 1);
        o << "\n";
      }
  }
  for (const auto& k : ck.other_keys) o << "  (other key '" << k << "' not used)\n";
  return o.str();
}

}  // namespace ha2g::convert
