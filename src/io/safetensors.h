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
// the file in errors. Throws ha2g::Error.
TensorFile parse_safetensors(std::string_view bytes, const std::string& source);
TensorFile load_safetensors(const std::string& path);

// Serializes tensors (any device/dtype among F64 F32 F16 BF16 I64 I32 I16 I8 U8 BOOL; made contiguous and
// moved to CPU) in name order without gaps; header padded with spaces to a multiple of 8.
std::string serialize_safetensors(const std::map<std::string, torch::Tensor>& tensors,
                                  const std::map<std::string, std::string>& metadata);
// Atomic write (temp file + rename).
void save_safetensors(const std::string& path, const std::map<std::string, torch::Tensor>& tensors,
                      const std::map<std::string, std::string>& metadata = {});

// dtype ↔ safetensors dtype string ("F32"...); Error for unsupported dtypes.
std::string safetensors_dtype_name(torch::ScalarType t);

}  // namespace ha2g
