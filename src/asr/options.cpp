// AsrOptions: YAML file, key=value overrides, JSON and help text, all from HA2G_ASR_FIELDS.
#include "asr/options.h"


#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <type_traits>

#include "common/atomic_file.h"
#include "common/error.h"
#include "common/yaml.h"

namespace ha2g::asr {
namespace {

constexpr const char* kDebianModelDir = "/usr/share/pocketsphinx/model/en-us";

// Text → field value. Every YAML scalar and every --asr-set value goes through here.
template <class T>
void parse_value(T& field, const std::string& text, const std::string& key, const std::string& where) {
  auto bad = [&](const char* expected) { fail(where, "key '" + key + "': '" + text + "' is not " + expected); };
  if constexpr (std::is_same_v<T, std::string>) {
    field = text;
  } else if constexpr (std::is_same_v<T, bool>) {
    if (text == "true" || text == "yes" || text == "on" || text == "1") field = true;
    else if (text == "false" || text == "no" || text == "off" || text == "0") field = false;
    else bad("a boolean");
  } else {
    char* end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v)) bad("a finite number");
    if constexpr (std::is_same_v<T, int64_t>) {
      if (v != std::floor(v) || std::fabs(v) > 9e15) bad("an integer");
      field = int64_t(v);
    } else {
      field = v;
    }
  }
}

bool set_field(AsrOptions& o, const std::string& key, const std::string& value, const std::string& where) {
#define HA2G_X_ASR(type, name, def, help) \
  if (key == #name) {                     \
    parse_value(o.name, value, key, where); \
    return true;                          \
  }
  HA2G_ASR_FIELDS(HA2G_X_ASR)
#undef HA2G_X_ASR
  return false;
}

std::string model_dir_of(const AsrOptions& o) {
  if (!o.model_dir.empty()) return o.model_dir;
  if (const char* env = std::getenv("HA2G_ASR_MODEL"); env && *env) return env;
  return kDebianModelDir;
}

std::string resolved(const std::string& explicit_path, const AsrOptions& o, const char* name, const char* what) {
  namespace fs = std::filesystem;
  const std::string p = explicit_path.empty() ? (fs::path(model_dir_of(o)) / name).string() : explicit_path;
  std::error_code ec;
  require(fs::exists(p, ec), p,
          std::string("speech recognition ") + what +
              " not found (install the Debian packages pocketsphinx-en-us and libpocketsphinx3, "
              "or set --asr-set model_dir=DIR / $HA2G_ASR_MODEL)");
  return p;
}

}  // namespace

std::string AsrOptions::hmm_path() const { return resolved(hmm, *this, "en-us", "acoustic model"); }
std::string AsrOptions::lm_path() const { return resolved(lm, *this, "en-us.lm.bin", "language model"); }
std::string AsrOptions::dict_path() const { return resolved(dict, *this, "cmudict-en-us.dict", "dictionary"); }

void AsrOptions::validate(const std::string& where) const {
  auto in = [&](double v, double lo, double hi, const char* key) {
    require(v >= lo && v <= hi, where,
            std::string(key) + " must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  };
  in(beam, 1e-300, 1, "beam");
  in(wbeam, 1e-300, 1, "wbeam");
  in(lw, 0.01, 100, "lw");
  in(wip, 1e-30, 1e10, "wip");
  in(double(threads), 0, 64, "threads");
  in(vad_threshold_db, 0, 60, "vad_threshold_db");
  in(vad_floor_dbfs, -120, 0, "vad_floor_dbfs");
  in(min_speech_s, 0, 5, "min_speech_s");
  in(min_pause_s, 0.01, 10, "min_pause_s");
  in(pad_s, 0, 5, "pad_s");
  in(max_chunk_s, 2, 120, "max_chunk_s");
  in(min_confidence, 0, 1, "min_confidence");
  in(warn_confidence, 0, 1, "warn_confidence");
  in(align_segment_s, 2, 300, "align_segment_s");
  in(align_max_segment_s, align_segment_s, 1200, "align_max_segment_s");
  in(skip_prob, 1e-100, 0.5, "skip_prob");
  in(max_words_per_second, 1, 50, "max_words_per_second");
  in(warn_match, 0, 1, "warn_match");
  in(double(max_audio_s), 1, 1e6, "max_audio_s");
  require(maxhmmpf == -1 || (maxhmmpf >= 100 && maxhmmpf <= 10000000), where, "maxhmmpf must be -1 or in [100, 1e7]");
}

AsrOptions load_asr_options(const std::string& path) {
  // A settings file is a few hundred bytes; 1 MiB bounds what an outside file can make the parser do.
  YAML::Node root = load_yaml_guarded(read_file(path, size_t(1) << 20), path);
  AsrOptions o;
  if (root.IsNull()) return o;
  require(root.IsMap(), path, "expected a mapping of asr settings");
  for (const auto& kv : root) {
    const std::string key = yaml_key(kv.first, path);
    const auto mark = kv.first.Mark();
    const std::string where = path + (mark.line >= 0 ? ":" + std::to_string(mark.line + 1) : "");
    require(kv.second.IsScalar() || kv.second.IsNull(), where, "key '" + key + "': expected a single value");
    require(set_field(o, key, kv.second.IsNull() ? "" : kv.second.Scalar(), where), where,
            "unknown asr setting '" + key + "'");
  }
  o.validate(path);
  return o;
}

void apply_asr_override(AsrOptions& o, const std::string& kv, const std::string& where) {
  const size_t eq = kv.find('=');
  require(eq != std::string::npos && eq > 0, where, "expected key=value, got '" + kv + "'");
  const std::string key = kv.substr(0, eq);
  require(set_field(o, key, kv.substr(eq + 1), where), where, "unknown asr setting '" + key + "'");
  o.validate(where);
}

nlohmann::json asr_options_to_json(const AsrOptions& o) {
  nlohmann::json j;
#define HA2G_X_ASR(type, name, def, help) j[#name] = o.name;
  HA2G_ASR_FIELDS(HA2G_X_ASR)
#undef HA2G_X_ASR
  return j;
}

std::string asr_options_help() {
  std::ostringstream s;
  const AsrOptions d;
  const nlohmann::json j = asr_options_to_json(d);
#define HA2G_X_ASR(type, name, def, help) s << "  " << #name << " (" << j[#name].dump() << "): " << help << "\n";
  HA2G_ASR_FIELDS(HA2G_X_ASR)
#undef HA2G_X_ASR
  return s.str();
}

}  // namespace ha2g::asr
