// Model-file metadata (see model_meta.h).
#include "modelfile/model_meta.h"

#include "common/error.h"
#include "skeleton/skeleton.h"

namespace ha2g {
namespace {

nlohmann::json parse_meta_json(const TensorFile& tf, const std::string& key, const std::string& path, bool required) {
  if (!tf.metadata.count(key)) {
    if (required) fail(path, "metadata key '" + key + "' is missing");
    return nullptr;
  }
  try {
    return nlohmann::json::parse(tf.metadata.at(key));
  } catch (const nlohmann::json::exception& e) {
    fail(path, "metadata '" + key + "' is not valid JSON");
  }
}

std::vector<std::string> string_list(const nlohmann::json& j, const std::string& key, const std::string& path) {
  std::vector<std::string> v;
  if (j.is_null()) return v;
  if (!j.is_array()) fail(path, "metadata '" + key + "' must be a list of strings");
  v.reserve(j.size());
  for (const auto& e : j) {
    if (!e.is_string()) fail(path, "metadata '" + key + "' must be a list of strings");
    v.push_back(e.get<std::string>());
  }
  return v;
}

std::vector<double> number_list(const nlohmann::json& j, const std::string& key, const std::string& path) {
  std::vector<double> v;
  if (j.is_null()) return v;
  if (!j.is_array()) fail(path, "metadata '" + key + "' must be a list of numbers");
  for (const auto& e : j) {
    if (!e.is_number()) fail(path, "metadata '" + key + "' must be a list of numbers");
    v.push_back(e.get<double>());
  }
  return v;
}

}  // namespace

nlohmann::json model_meta_json(const TensorFile& tf, const std::string& key, const std::string& path, bool required) {
  return parse_meta_json(tf, key, path, required);
}

void check_file_format(const TensorFile& tf, const std::string& path, const char* format) {
  const std::string f = tf.meta("format");
  require(f == format, path,
          f.empty() ? std::string("not a ") + format + " file (no 'format' metadata)"
                    : "not a " + std::string(format) + " file (format '" + f + "')");
  const std::string ver = tf.meta("version");
  int v = 0;
  try {
    v = std::stoi(ver);
  } catch (...) {
    fail(path, "bad 'version' metadata '" + ver + "'");
  }
  require(v >= 1 && v <= kModelFileVersion, path,
          "file format version " + ver + " is not supported by this build (supports 1.." +
              std::to_string(kModelFileVersion) + ")");
}

ModelFileMeta parse_model_file_meta(const TensorFile& tf, const std::string& path) {
  check_file_format(tf, path, kModelFileFormat);
  ModelFileMeta r;
  r.config = config_from_json(parse_meta_json(tf, "config", path, true), path + " (config metadata)");
  r.info.hint = tf.meta("hint");
  r.info.words = string_list(parse_meta_json(tf, "words", path, false), "words", path);
  r.info.speakers = string_list(parse_meta_json(tf, "speakers", path, false), "speakers", path);
  r.info.mean_dir_vec = number_list(parse_meta_json(tf, "mean_dir_vec", path, false), "mean_dir_vec", path);
  r.info.mean_pose = number_list(parse_meta_json(tf, "mean_pose", path, false), "mean_pose", path);
  auto training = parse_meta_json(tf, "training", path, false);
  r.info.training = training.is_null() ? nlohmann::json::object() : training;
  const Skeleton& sk = config_skeleton(r.config);
  require(r.info.mean_dir_vec.empty() || int64_t(r.info.mean_dir_vec.size()) == sk.pose_dim(), path,
          "mean_dir_vec metadata has the wrong length");
  require(r.info.mean_pose.empty() || int64_t(r.info.mean_pose.size()) == 3 * sk.n_joints, path,
          "mean_pose metadata has the wrong length");
  require(r.info.words.empty() || int64_t(r.info.words.size()) == r.config.n_words, path,
          "word vocabulary has " + std::to_string(r.info.words.size()) + " entries, config n_words is " +
              std::to_string(r.config.n_words));
  require(r.info.speakers.empty() || int64_t(r.info.speakers.size()) == r.config.n_speakers, path,
          "speaker list has " + std::to_string(r.info.speakers.size()) + " entries, config n_speakers is " +
              std::to_string(r.config.n_speakers));
  r.has_discriminator = tf.meta("has_discriminator", "true") == "true";
  return r;
}

}  // namespace ha2g
