// safetensors reader/writer: our checkpoint and fixture format.
// Layout: u64 LE header length N, N bytes of JSON {name: {dtype, shape, data_offsets}, "__metadata__": {str: str}},
// then raw little-endian row-major tensor data (offsets relative to the end of the header).
#pragma once
#include <torch/torch.h>

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>

namespace ha2g {

struct TensorFile {
  std::map<std::string, torch::Tensor> tensors;    // name → CPU tensor (contiguous, owns its memory)
  std::map<std::string, std::string> metadata;     // "__metadata__" (string → string)

  bool has(const std::string& name) const { return tensors.count(name) != 0; }
  // The tensor named `name`; Error naming `source` and the tensor when absent.
  const torch::Tensor& at(const std::string& name) const;
  std::string meta(const std::string& key, const std::string& def = "") const;
  std::string source;  // file name, for error messages
  // map_safetensors: the file's mapping, which the tensors view (they keep it alive).
  std::shared_ptr<const void> mapping;
  size_t mapping_size = 0;
  // Gives the memory pages under `t` (a tensor of this file) back to the system; reading them again maps
  // the file's pages again. No-op for tensors that own their memory.
  void release(const torch::Tensor& t) const;
};

// Parses a safetensors image held in memory. Every size, offset and dtype is validated; `source` names
// the file in errors; a file that carries a content digest (metadata kDigestKey) must match it. Throws
// ha2g::Error.
TensorFile parse_safetensors(std::string_view bytes, const std::string& source);
TensorFile load_safetensors(const std::string& path);
// load_safetensors without a copy of the data: the file is mapped (private, copy-on-write) and each tensor
// whose offset suits its dtype views the mapping (others are copied); the digest check gives each tensor's
// pages back as it goes (release). For the model loaders, which copy the tensors into a model and drop
// the TensorFile: the file's data is then never resident all at once beside the model (a full-size model
// file is 211 MB). Same checks and errors as load_safetensors. The file must not be truncated while a
// view of it is alive.
TensorFile map_safetensors(const std::string& path);

// Serializes tensors (any device/dtype among F64 F32 F16 BF16 I64 I32 I16 I8 U8 BOOL; made contiguous and
// moved to CPU) in name order without gaps; header padded with spaces to a multiple of 8. With `digest`
// the metadata also records a 64-bit content digest of every tensor (names, dtypes, shapes, bytes) and of
// the other metadata, which
// parse_safetensors verifies: damage anywhere in the file is then an Error, not silently different weights.
std::string serialize_safetensors(const std::map<std::string, torch::Tensor>& tensors,
                                  const std::map<std::string, std::string>& metadata, bool digest = false);
// Atomic write (temp file + rename).
void save_safetensors(const std::string& path, const std::map<std::string, torch::Tensor>& tensors,
                      const std::map<std::string, std::string>& metadata = {}, bool digest = false);

inline constexpr const char* kDigestKey = "ha2g.digest";
// The digest of CPU-contiguous tensors and the metadata (all but kDigestKey itself) as 16 hex digits.
// `after` (optional) sees each tensor once it has been hashed.
std::string tensor_digest(const std::map<std::string, torch::Tensor>& tensors,
                          const std::map<std::string, std::string>& metadata,
                          const std::function<void(const torch::Tensor&)>& after = {});

// dtype ↔ safetensors dtype string ("F32"...); Error for unsupported dtypes.
std::string safetensors_dtype_name(torch::ScalarType t);

}  // namespace ha2g
