// Reading a published HA2G / FGD-autoencoder checkpoint (.bin from the official training code): the pieces
// of its pickle (args, vocabularies, epoch, pose_dim, state dicts) without Python. Knows HA2G's checkpoint
// layout but not our model; convert/import.h maps it onto our model files.
#pragma once
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <map>
#include <string>
#include <vector>

#include "io/pickle.h"

namespace ha2g::convert {

// A published model.vocab.Vocab.
struct PublishedVocab {
  bool present = false;
  std::string name;
  int64_t n_words = 0;
  std::map<std::string, int64_t> word2index;  // as stored (the special tokens are not in it)
  std::vector<std::string> index2word;        // by index, n_words long ("" where the pickle has no entry)
  torch::Tensor word_embedding_weights;       // numpy array (n_words, dim) or undefined
};

struct PublishedCheckpoint {
  std::string source, prefix;
  nlohmann::json args = nlohmann::json::object();  // the argparse.Namespace as JSON
  int64_t epoch = -1, pose_dim = -1;               // -1 when absent
  PublishedVocab lang, speaker;
  // "gen_dict_1" → state dict in file order (name, tensor).
  std::map<std::string, std::vector<std::pair<std::string, torch::Tensor>>> state_dicts;
  // "<dict>.<key>" → "<dict>.<key>" of the earlier entry whose storage view it repeats exactly
  // (weight-norm convs appear twice: conv1.* and net.0.*).
  std::map<std::string, std::string> aliases;
  // Where each state-dict tensor lives: "<dict>.<key>" → storage key / offset / sizes / strides.
  std::map<std::string, pickle::TensorRef> refs;
  std::vector<std::string> other_keys;  // top-level keys we do not interpret
  bool has_data = true;                  // false: tensors are shapes only (device Meta)
};

// The object classes of published checkpoints that are read as attribute maps.
std::vector<std::string> published_object_classes();

// Reads the file (load_data = false: no tensor data, for --info). Error naming the file for anything that is
// not a torch zip checkpoint whose top level is a dict, or whose state dicts hold non-tensors.
PublishedCheckpoint read_published_checkpoint(const std::string& path, bool load_data = true);

// Human-readable listing of everything inside (for `ha2g import --info`).
std::string describe_published(const PublishedCheckpoint& ck, bool list_tensors);

}  // namespace ha2g::convert
