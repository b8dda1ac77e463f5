// The guarded YAML loader of outside files (see yaml.h).
#include "common/yaml.h"

#include <yaml-cpp/eventhandler.h>

#include <sstream>

#include "common/error.h"

namespace ha2g {

namespace {
// yaml-cpp turns an alias into a shared node — even one that contains itself (`&a [*a]`, endless recursion
// when read) — and aliases of aliases expand exponentially ("billion laughs"). Configs and settings have no
// use for either, so the parser's event stream is checked first: no alias, nesting at most kMaxYamlDepth.
constexpr int kMaxYamlDepth = 16;

class YamlGuard : public YAML::EventHandler {
 public:
  explicit YamlGuard(std::string source) : source_(std::move(source)) {}
  void OnDocumentStart(const YAML::Mark&) override {}
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
  void OnAlias(const YAML::Mark& m, YAML::anchor_t) override {
    fail(source_, "line " + std::to_string(m.line + 1) + ": YAML aliases (*name) are not allowed in configs");
  }
  void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t, const std::string&) override {}
  void OnSequenceStart(const YAML::Mark& m, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override { open(m); }
  void OnSequenceEnd() override { --depth_; }
  void OnMapStart(const YAML::Mark& m, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override { open(m); }
  void OnMapEnd() override { --depth_; }

 private:
  void open(const YAML::Mark& m) {
    if (++depth_ > kMaxYamlDepth)
      fail(source_, "line " + std::to_string(m.line + 1) + ": nested deeper than " + std::to_string(kMaxYamlDepth) + " levels");
  }
  std::string source_;
  int depth_ = 0;
};

}  // namespace

YAML::Node load_yaml_guarded(const std::string& text, const std::string& source) {
  try {
    std::istringstream in(text);
    YAML::Parser parser(in);
    YamlGuard guard(source);
    // The first document only, as YAML::Load reads: on some broken inputs (", 2]28", found by fuzz_config)
    // yaml-cpp's parser reports empty documents forever, so looping to the end would hang.
    parser.HandleNextDocument(guard);
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    fail(source, std::string("YAML syntax error: ") + e.what());
  }
}

std::string yaml_key(const YAML::Node& key, const std::string& source) {
  if (!key.IsScalar())
    fail(source, "line " + std::to_string(key.Mark().line + 1) + ": a key must be a plain name, not a list or map");
  return key.Scalar();
}

}  // namespace ha2g
