// safetensors reader/writer: our checkpoint and fixture format.
// Layout: u64 LE header length N, N bytes of JSON {name: {dtype, shape, data_offsets}, "__metadata__": {str: str}},
// then raw little-endian row-major tensor data (offsets relative to the end of the header).
#pragma once
#include <torch/torch.h>

#include <map>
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
};

// Parses a safetensors image held in memory. Every size, offset and dtype is validated; `source` names
// the file in errors; a file that carries a content digest (metadata kDigestKey) must match it. Throws
// ha2g::Error.
TensorFile parse_safetensors(std::string_view bytes, const std::string& source);
TensorFile load_safetensors(const std::string& path);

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
std::string tensor_digest(const std::map<std::string, torch::Tensor>& tensors,
                          const std::map<std::string, std::string>& metadata);

// dtype ↔ safetensors dtype string ("F32"...); Error for unsupported dtypes.
std::string safetensors_dtype_name(torch::ScalarType t);

}  // namespace ha2g
