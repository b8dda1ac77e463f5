// State-dict export and the strict loader (every problem reported by tensor name, nothing half-loaded).
#include "model/weights.h"

#include <sstream>

#include "common/error.h"

namespace ha2g {

StateDict state_dict(const torch::nn::Module& m, const std::string& prefix) {
  StateDict sd;
  for (const auto& p : m.named_parameters(true)) sd[prefix + p.key()] = p.value().detach();
  for (const auto& b : m.named_buffers(true)) sd[prefix + b.key()] = b.value().detach();
  return sd;
}

StateDict strip_prefix(const StateDict& sd, const std::string& prefix) {
  StateDict out;
  for (const auto& [k, v] : sd)
    if (k.compare(0, prefix.size(), prefix) == 0) out[k.substr(prefix.size())] = v;
  return out;
}

StateDict add_prefix(const StateDict& sd, const std::string& prefix) {
  StateDict out;
  for (const auto& [k, v] : sd) out[prefix + k] = v;
  return out;
}

namespace {
// "name [shape]" lists, capped so that a completely wrong file still gives a readable one-line error.
struct Problems {
  std::vector<std::string> missing, unexpected, shape, dtype, nonfinite;
  bool empty() const { return missing.empty() && unexpected.empty() && shape.empty() && dtype.empty() && nonfinite.empty(); }
  std::string str() const {
    std::ostringstream os;
    auto list = [&](const char* title, const std::vector<std::string>& v) {
      if (v.empty()) return;
      if (os.tellp() > 0) os << "; ";
      os << title << " (" << v.size() << "): ";
      const size_t cap = 12;
      for (size_t i = 0; i < v.size() && i < cap; ++i) os << (i ? ", " : "") << v[i];
      if (v.size() > cap) os << ", ... " << (v.size() - cap) << " more";
    };
    list("missing tensors", missing);
    list("unexpected tensors", unexpected);
    list("shape mismatch", shape);
    list("dtype mismatch", dtype);
    list("non-finite values", nonfinite);
    return os.str();
  }
};
}  // namespace

void load_state_dict(torch::nn::Module& m, const StateDict& sd, const std::string& source, const LoadOptions& opt) {
  StateDict expected;
  for (const auto& p : m.named_parameters(true)) expected[p.key()] = p.value();
  for (const auto& b : m.named_buffers(true)) expected[b.key()] = b.value();
  Problems pr;
  for (const auto& [name, dst] : expected) {
    auto it = sd.find(name);
    if (it == sd.end()) {
      if (!opt.allow_missing) pr.missing.push_back(name + " " + shape_str(dst.sizes().vec()));
      continue;
    }
    const auto& src = it->second;
    if (!src.defined()) {
      pr.missing.push_back(name + " (undefined)");
      continue;
    }
    if (src.sizes() != dst.sizes()) {
      pr.shape.push_back(name + " got " + shape_str(src.sizes().vec()) + " expected " + shape_str(dst.sizes().vec()));
      continue;
    }
    if (dst.is_floating_point() != src.is_floating_point() || src.scalar_type() == torch::kBool ||
        src.is_complex()) {
      pr.dtype.push_back(name + " got " + std::string(c10::toString(src.scalar_type())) + " expected " +
                         std::string(c10::toString(dst.scalar_type())));
      continue;
    }
    if (opt.check_finite && src.is_floating_point() && src.numel() > 0 && !torch::isfinite(src).all().item<bool>())
      pr.nonfinite.push_back(name);
    if (opt.release) opt.release(src);
  }
  if (!opt.allow_unexpected)
    for (const auto& [name, t] : sd)
      if (!expected.count(name)) pr.unexpected.push_back(name + " " + shape_str(t.sizes().vec()));
  if (!pr.empty()) fail(source, pr.str());
  torch::NoGradGuard ng;
  for (auto& [name, dst] : expected) {
    auto it = sd.find(name);
    if (it == sd.end()) continue;
    dst.copy_(it->second.to(dst.device(), dst.scalar_type()));
    if (opt.release) opt.release(it->second);
  }
}

}  // namespace ha2g
