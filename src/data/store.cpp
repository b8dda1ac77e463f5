// Dataset store: LMDB environment + safetensors records (see store.h).
#include "data/store.h"

#include <lmdb.h>

#include <cmath>
#include <cstring>
#include <filesystem>

#include "common/atomic_file.h"
#include "common/error.h"
#include "data/lmdb_check.h"
#include "io/safetensors.h"
#include "text/words.h"

namespace ha2g::data {
namespace fs = std::filesystem;

int split_index(const std::string& name) {
  for (int i = 0; i < kNumSplits; ++i)
    if (name == kSplitNames[i]) return i;
  fail("split", "unknown split '" + name + "' (expected train, val or test)");
}

namespace {

constexpr const char* kMetaKey = "meta";
// Records larger than this are refused on read (a 42-frame TED-Expressive record is ~150 KB).
constexpr size_t kMaxRecordBytes = size_t(64) << 20;
// Bounds on stored positions: far beyond any recording, small enough that no arithmetic on them overflows.
constexpr int64_t kMaxFrame = int64_t(1) << 40;
constexpr double kMaxSeconds = 1e9;

void check_lmdb(int rc, const std::string& where, const std::string& what) {
  if (rc != MDB_SUCCESS) fail(where, what + ": " + mdb_strerror(rc));
}

std::string key_of(int64_t i) {
  std::string k(8, '\0');
  for (int b = 0; b < 8; ++b) k[size_t(b)] = char((uint64_t(i) >> (8 * (7 - b))) & 0xff);
  return k;
}

void require_tensor(const TensorFile& f, const std::string& name, torch::ScalarType dt,
                    const std::vector<int64_t>& shape, const std::string& where) {
  require(f.has(name), where, "missing tensor '" + name + "'");
  const auto& t = f.at(name);
  require(t.scalar_type() == dt, where, "tensor '" + name + "' has dtype " + safetensors_dtype_name(t.scalar_type()) +
                                            ", expected " + safetensors_dtype_name(dt));
  require(t.sizes().vec() == shape, where,
          "tensor '" + name + "' has shape " + shape_str(t.sizes().vec()) + ", expected " + shape_str(shape));
}

void require_finite(const torch::Tensor& t, const std::string& name, const std::string& where) {
  require(torch::isfinite(t).all().item<bool>(), where, "tensor '" + name + "' has non-finite values");
}

std::string meta_str(const TensorFile& f, const std::string& key, const std::string& where) {
  auto it = f.metadata.find(key);
  require(it != f.metadata.end(), where, "missing metadata field '" + key + "'");
  return it->second;
}

nlohmann::json meta_json(const TensorFile& f, const std::string& key, const std::string& where) {
  const std::string s = meta_str(f, key, where);
  try {
    return nlohmann::json::parse(s);
  } catch (const std::exception&) {
    fail(where, "metadata field '" + key + "' is not valid JSON");
  }
}

double meta_double(const TensorFile& f, const std::string& key, const std::string& where) {
  auto j = meta_json(f, key, where);
  require(j.is_number(), where, "metadata field '" + key + "' is not a number");
  double v = j.get<double>();
  require(std::isfinite(v), where, "metadata field '" + key + "' is not finite");
  return v;
}

int64_t meta_int(const TensorFile& f, const std::string& key, const std::string& where) {
  auto j = meta_json(f, key, where);
  require(j.is_number_integer(), where, "metadata field '" + key + "' is not an integer");
  return j.get<int64_t>();
}

std::string num(double v) { return nlohmann::json(v).dump(); }

torch::Tensor vec_tensor(const std::vector<double>& v) { return torch::tensor(v, torch::kFloat64); }

std::vector<double> tensor_vec(const TensorFile& f, const std::string& name, int64_t n, const std::string& where) {
  require_tensor(f, name, torch::kFloat64, {n}, where);
  const auto& t = f.at(name);
  require_finite(t, name, where);
  return std::vector<double>(t.data_ptr<double>(), t.data_ptr<double>() + n);
}

nlohmann::json geometry_json(const WindowGeometry& g) {
  return {{"n_poses", g.n_poses},           {"window_frames", g.window_frames}, {"stride", g.stride},
          {"fps", g.fps},                   {"audio_samples", g.audio_samples}, {"window_audio", g.window_audio},
          {"spec_frames", g.spec_frames},   {"window_spec", g.window_spec},     {"n_mels", g.n_mels},
          {"sample_rate", g.sample_rate}};
}

WindowGeometry geometry_from_json(const nlohmann::json& j, const std::string& where) {
  WindowGeometry g;
  auto geti = [&](const char* k, int64_t lo, int64_t hi) {
    require(j.contains(k) && j[k].is_number_integer(), where, std::string("geometry lacks integer '") + k + "'");
    int64_t v = j[k].get<int64_t>();
    require(v >= lo && v <= hi, where, std::string("geometry '") + k + "' out of range");
    return v;
  };
  g.n_poses = geti("n_poses", 1, 10000);
  g.window_frames = geti("window_frames", g.n_poses, 10000);
  g.stride = geti("stride", 1, 10000);
  require(j.contains("fps") && j["fps"].is_number(), where, "geometry lacks 'fps'");
  g.fps = j["fps"].get<double>();
  require(g.fps > 0 && g.fps < 1000, where, "geometry 'fps' out of range");
  g.audio_samples = geti("audio_samples", 1, int64_t(1) << 26);
  g.window_audio = geti("window_audio", 1, int64_t(1) << 26);
  g.spec_frames = geti("spec_frames", 1, 1 << 20);
  g.window_spec = geti("window_spec", g.spec_frames, 1 << 20);
  g.n_mels = geti("n_mels", 1, 4096);
  g.sample_rate = int(geti("sample_rate", 1000, 384000));
  return g;
}

// numpy.pad(mode='symmetric') index for position i of a length-n signal extended at the end.
int64_t symmetric_index(int64_t i, int64_t n) {
  int64_t m = i % (2 * n);
  return m < n ? m : 2 * n - 1 - m;
}

}  // namespace

// ---------------------------------------------------------------------------------------------- records

std::string serialize_record(const WindowRecord& r) {
  std::map<std::string, torch::Tensor> t{
      {"dir_vec", r.dir_vec.to(torch::kFloat32).contiguous()},
      {"keypoints", r.keypoints.to(torch::kFloat32).contiguous()},
      {"audio", r.audio.contiguous()},
      {"mel", r.mel.to(torch::kFloat16).contiguous()},
      {"word_slots", r.word_slots.to(torch::kInt64).contiguous()},
      {"speaker", torch::tensor(r.speaker, torch::kInt64)},
  };
  nlohmann::json words = nlohmann::json::array();
  for (const auto& w : r.words) words.push_back({w.text, w.start, w.end});
  std::map<std::string, std::string> m{
      {"vid", r.vid},
      {"clip", r.clip},
      {"clip_index", std::to_string(r.clip_index)},
      {"start_frame", std::to_string(r.start_frame)},
      {"end_frame", std::to_string(r.end_frame)},
      {"start_time", num(r.start_time)},
      {"end_time", num(r.end_time)},
      {"words", words.dump()},
  };
  return serialize_safetensors(t, m);
}

WindowRecord parse_record(std::string_view bytes, const WindowGeometry& g, const Skeleton& sk,
                          const std::string& where) {
  TensorFile f = parse_safetensors(bytes, where);
  require(f.tensors.size() == 6, where, "record has " + std::to_string(f.tensors.size()) + " tensors, expected 6");
  WindowRecord r;
  require_tensor(f, "dir_vec", torch::kFloat32, {g.window_frames, sk.pose_dim()}, where);
  require_tensor(f, "keypoints", torch::kFloat32, {g.window_frames, sk.n_joints, 3}, where);
  require(f.has("audio"), where, "missing tensor 'audio'");
  const auto adt = f.at("audio").scalar_type();
  require_tensor(f, "audio", adt == torch::kFloat16 ? torch::kFloat16 : torch::kFloat32, {g.window_audio}, where);
  require_tensor(f, "mel", torch::kFloat16, {g.n_mels, g.window_spec}, where);
  require_tensor(f, "word_slots", torch::kInt64, {g.n_poses}, where);
  require_tensor(f, "speaker", torch::kInt64, {}, where);
  for (const char* n : {"dir_vec", "keypoints", "audio", "mel"}) require_finite(f.at(n), n, where);
  r.dir_vec = f.at("dir_vec");
  r.keypoints = f.at("keypoints");
  r.audio = f.at("audio");
  r.mel = f.at("mel");
  r.word_slots = f.at("word_slots");
  require(r.word_slots.min().item<int64_t>() >= 0, where, "negative word slot");
  r.speaker = f.at("speaker").item<int64_t>();
  require(r.speaker >= 0, where, "negative speaker index");
  r.vid = meta_str(f, "vid", where);
  r.clip = meta_str(f, "clip", where);
  r.clip_index = meta_int(f, "clip_index", where);
  r.start_frame = meta_int(f, "start_frame", where);
  r.end_frame = meta_int(f, "end_frame", where);
  // Compared without subtracting first: crafted values near INT64_MIN/MAX must not overflow.
  require(r.start_frame >= 0 && r.start_frame <= kMaxFrame && r.end_frame == r.start_frame + g.window_frames, where,
          "inconsistent frame range");
  r.start_time = meta_double(f, "start_time", where);
  r.end_time = meta_double(f, "end_time", where);
  require(std::fabs(r.start_time) <= kMaxSeconds && std::fabs(r.end_time) <= kMaxSeconds, where, "window time out of range");
  require(r.end_time > r.start_time, where, "end_time must be after start_time");
  auto words = meta_json(f, "words", where);
  require(words.is_array(), where, "metadata 'words' must be an array");
  for (const auto& w : words) {
    require(w.is_array() && w.size() == 3 && w[0].is_string() && w[1].is_number() && w[2].is_number(), where,
            "metadata 'words' entries must be [text, start, end]");
    r.words.push_back({w[0].get<std::string>(), w[1].get<double>(), w[2].get<double>()});
    require(std::isfinite(r.words.back().start) && std::isfinite(r.words.back().end) &&
                std::fabs(r.words.back().start) <= kMaxSeconds && std::fabs(r.words.back().end) <= kMaxSeconds,
            where, "word time not finite or out of range");
  }
  return r;
}

// ---------------------------------------------------------------------------------------------- metadata

std::string serialize_meta(const DatasetMeta& m) {
  std::map<std::string, torch::Tensor> t{
      {"norm.mean_dir_vec", vec_tensor(m.norm_mean_dir_vec)}, {"norm.mean_pose", vec_tensor(m.norm_mean_pose)},
      {"stats.mean_dir_vec", vec_tensor(m.stats.mean_dir_vec)}, {"stats.mean_pose", vec_tensor(m.stats.mean_pose)},
      {"stats.avg_angle", vec_tensor(m.stats.avg_angle)},       {"stats.var_angle", vec_tensor(m.stats.var_angle)},
      {"stats.change_angle", vec_tensor(m.stats.change_angle)},
  };
  std::map<std::string, std::string> md{
      {"format", m.format},
      {"version", std::to_string(m.version)},
      {"skeleton", m.skeleton},
      {"geometry", geometry_json(m.geometry).dump()},
      {"stats.n_frames", std::to_string(m.stats.n_frames)},
      {"stats.n_windows", std::to_string(m.stats.n_windows)},
      {"vocab", m.words.to_json().dump()},
      {"speakers", m.speakers.to_json().dump()},
      {"split_sizes", nlohmann::json(std::vector<int64_t>(m.split_sizes.begin(), m.split_sizes.end())).dump()},
      {"build_report", m.build_report.is_null() ? "{}" : m.build_report.dump()},
  };
  return serialize_safetensors(t, md);
}

DatasetMeta parse_meta(std::string_view bytes, const std::string& where) {
  TensorFile f = parse_safetensors(bytes, where);
  DatasetMeta m;
  require(meta_str(f, "format", where) == "ha2g-dataset", where, "not an ha2g dataset (format field)");
  m.version = int(meta_int(f, "version", where));
  require(m.version == 1, where, "unsupported dataset version " + std::to_string(m.version) + " (this build reads 1)");
  m.skeleton = meta_str(f, "skeleton", where);
  const Skeleton* sk = nullptr;
  try {
    sk = &skeleton_by_name(m.skeleton);
  } catch (const Error& e) {
    fail(where, e.detail());
  }
  m.geometry = geometry_from_json(meta_json(f, "geometry", where), where);
  const int64_t D = sk->pose_dim(), P = 3 * sk->n_joints, A = int64_t(sk->angle_pairs.size());
  m.norm_mean_dir_vec = tensor_vec(f, "norm.mean_dir_vec", D, where);
  m.norm_mean_pose = tensor_vec(f, "norm.mean_pose", P, where);
  m.stats.mean_dir_vec = tensor_vec(f, "stats.mean_dir_vec", D, where);
  m.stats.mean_pose = tensor_vec(f, "stats.mean_pose", P, where);
  m.stats.avg_angle = tensor_vec(f, "stats.avg_angle", A, where);
  m.stats.var_angle = tensor_vec(f, "stats.var_angle", A, where);
  m.stats.change_angle = tensor_vec(f, "stats.change_angle", A, where);
  m.stats.n_frames = meta_int(f, "stats.n_frames", where);
  m.stats.n_windows = meta_int(f, "stats.n_windows", where);
  m.words = Vocab::from_json(meta_json(f, "vocab", where), where + " (vocab)");
  m.speakers = Vocab::from_json(meta_json(f, "speakers", where), where + " (speakers)");
  require(m.words.kind() == Vocab::Kind::kWords && m.speakers.kind() == Vocab::Kind::kSpeakers, where,
          "vocabulary kinds swapped");
  auto sizes = meta_json(f, "split_sizes", where);
  require(sizes.is_array() && sizes.size() == kNumSplits, where, "split_sizes must be an array of 3");
  for (int i = 0; i < kNumSplits; ++i) {
    require(sizes[size_t(i)].is_number_integer() && sizes[size_t(i)].get<int64_t>() >= 0, where, "bad split size");
    m.split_sizes[size_t(i)] = sizes[size_t(i)].get<int64_t>();
  }
  m.build_report = meta_json(f, "build_report", where);
  return m;
}

// ---------------------------------------------------------------------------------------------- samples

double window_crop_end(const WindowRecord& r, const WindowGeometry& g) {
  // The published loader: the 34-frame crop of the 42-frame window ends at start + (end − start)·34/42.
  return r.start_time + (r.end_time - r.start_time) * double(g.n_poses) / double(g.window_frames);
}

torch::Tensor window_word_slots(const WindowRecord& r, const WindowGeometry& g, const Vocab& vocab) {
  // Frame duration = the crop's span / 34 (float64, as written in the published code).
  const double sample_end = window_crop_end(r, g);
  std::vector<Word> words;
  words.reserve(r.words.size());
  for (const auto& w : r.words) words.push_back({w.text, w.start, w.end});
  const auto slots = frame_word_slots(
      words, [&](const std::string& w) { return vocab.index(w); }, r.start_time, sample_end, g.n_poses,
      (sample_end - r.start_time) / double(g.n_poses));
  return torch::tensor(slots, torch::kInt64);
}

Sample crop_record(const WindowRecord& r, const WindowGeometry& g, const Vocab* vocab) {
  Sample s;
  s.poses = r.dir_vec.slice(0, 0, g.n_poses).contiguous();
  s.keypoints = r.keypoints.slice(0, 0, g.n_poses).contiguous();
  s.mel = r.mel.slice(1, 0, g.spec_frames).to(torch::kFloat32).contiguous();
  // make_audio_fixed_length: cut, or pad at the end with numpy's 'symmetric' mode.
  auto a = r.audio.to(torch::kFloat32).contiguous();
  const int64_t n = a.size(0);
  if (n >= g.audio_samples) {
    s.audio = a.slice(0, 0, g.audio_samples).contiguous();
  } else {
    s.audio = torch::empty({g.audio_samples}, torch::kFloat32);
    const float* src = a.data_ptr<float>();
    float* dst = s.audio.data_ptr<float>();
    for (int64_t i = 0; i < g.audio_samples; ++i) dst[i] = n == 0 ? 0.f : src[symmetric_index(i, n)];
  }
  if (vocab) {
    s.words = window_word_slots(r, g, *vocab);
  } else {
    s.words = r.word_slots;
  }
  s.speaker = r.speaker;
  s.vid = r.vid;
  s.start_time = r.start_time;
  s.end_time = window_crop_end(r, g);
  return s;
}

// ---------------------------------------------------------------------------------------------- reading

struct Dataset::Env {
  MDB_env* env = nullptr;
  MDB_dbi meta = 0, split[kNumSplits] = {0, 0, 0};
  ~Env() {
    if (env) mdb_env_close(env);
  }
};

Dataset::~Dataset() = default;

std::shared_ptr<const Dataset> Dataset::open(const std::string& dir) {
  require(fs::is_directory(dir), dir, "dataset folder not found");
  require(fs::is_regular_file(fs::path(dir) / "data.mdb"), dir, "not a dataset folder (no data.mdb)");
  // LMDB does not validate its pages: check the file's structure before LMDB maps it.
  const LmdbFileInfo lf = check_lmdb_file((fs::path(dir) / "data.mdb").string());
  for (const char* name : {kMetaKey, kSplitNames[0], kSplitNames[1], kSplitNames[2]})
    require(lf.entries.count(name) != 0, dir,
            std::string("dataset has no '") + name + "' table (incomplete or corrupt build)");
  std::shared_ptr<Dataset> ds(new Dataset());
  ds->dir_ = dir;
  ds->env_ = std::make_unique<Env>();
  auto& e = *ds->env_;
  check_lmdb(mdb_env_create(&e.env), dir, "cannot create LMDB environment");
  check_lmdb(mdb_env_set_maxdbs(e.env, 8), dir, "LMDB");
  check_lmdb(mdb_env_set_maxreaders(e.env, 256), dir, "LMDB");
  // Read-only and lock-free: a built dataset never changes, and it may live on a read-only share.
  // MDB_NOTLS lets worker threads share the environment with their own read transactions.
  int rc = mdb_env_open(e.env, dir.c_str(), MDB_RDONLY | MDB_NOLOCK | MDB_NOTLS, 0644);
  if (rc != MDB_SUCCESS) fail(dir, std::string("cannot open dataset (corrupt or not LMDB): ") + mdb_strerror(rc));
  MDB_envinfo ei;
  MDB_stat es;
  check_lmdb(mdb_env_info(e.env, &ei), dir, "LMDB");
  check_lmdb(mdb_env_stat(e.env, &es), dir, "LMDB");
  // The file may have changed between the check and the open: the same pages, or refuse.
  // Every value LMDB can hand out was checked to lie inside the file (check_lmdb_file).
  require(es.ms_psize == lf.page_size && ei.me_last_pgno == lf.last_page, dir, "data.mdb changed while it was opened");
  MDB_txn* txn = nullptr;
  check_lmdb(mdb_txn_begin(e.env, nullptr, MDB_RDONLY, &txn), dir, "cannot read dataset");
  auto open_db = [&](const char* name, MDB_dbi* dbi) {
    int r = mdb_dbi_open(txn, name, 0, dbi);
    if (r != MDB_SUCCESS) {
      mdb_txn_abort(txn);
      fail(dir, std::string("dataset has no '") + name + "' table (incomplete or corrupt build): " + mdb_strerror(r));
    }
  };
  open_db(kMetaKey, &e.meta);
  for (int i = 0; i < kNumSplits; ++i) open_db(kSplitNames[i], &e.split[i]);
  MDB_val k{std::strlen(kMetaKey), const_cast<char*>(kMetaKey)}, v;
  rc = mdb_get(txn, e.meta, &k, &v);
  if (rc != MDB_SUCCESS) {
    mdb_txn_abort(txn);
    fail(dir, "dataset has no metadata record (incomplete build?)");
  }
  if (v.mv_size > kMaxRecordBytes) {
    mdb_txn_abort(txn);
    fail(dir, "metadata record too large (" + std::to_string(v.mv_size) + " bytes)");
  }
  try {
    ds->meta_ = parse_meta(std::string_view(static_cast<const char*>(v.mv_data), v.mv_size), dir + " (metadata record)");
    for (int i = 0; i < kNumSplits; ++i) {
      MDB_stat st;
      check_lmdb(mdb_stat(txn, e.split[i], &st), dir, "LMDB stat");
      require(int64_t(st.ms_entries) == ds->meta_.split_sizes[size_t(i)], dir,
              std::string("split '") + kSplitNames[i] + "' has " + std::to_string(st.ms_entries) +
                  " records but the metadata says " + std::to_string(ds->meta_.split_sizes[size_t(i)]));
    }
  } catch (...) {
    mdb_txn_abort(txn);
    throw;
  }
  // Committing (not aborting) keeps the table handles opened in this transaction valid for later ones.
  check_lmdb(mdb_txn_commit(txn), dir, "cannot read dataset");
  ds->sk_ = &skeleton_by_name(ds->meta_.skeleton);
  return ds;
}

WindowRecord Dataset::record(int split, int64_t i) const {
  require(split >= 0 && split < kNumSplits, dir_, "bad split index");
  const std::string where = dir_ + " (" + kSplitNames[split] + " record " + std::to_string(i) + ")";
  require(i >= 0 && i < size(split), where, "index out of range (split has " + std::to_string(size(split)) + ")");
  MDB_txn* txn = nullptr;
  check_lmdb(mdb_txn_begin(env_->env, nullptr, MDB_RDONLY, &txn), where, "cannot read");
  const std::string key = key_of(i);
  MDB_val k{key.size(), const_cast<char*>(key.data())}, v;
  int rc = mdb_get(txn, env_->split[split], &k, &v);
  if (rc != MDB_SUCCESS) {
    mdb_txn_abort(txn);
    fail(where, std::string("record missing: ") + mdb_strerror(rc));
  }
  if (v.mv_size > kMaxRecordBytes) {
    mdb_txn_abort(txn);
    fail(where, "record too large (" + std::to_string(v.mv_size) + " bytes)");
  }
  WindowRecord r;
  try {
    // parse_safetensors copies the tensors out of the map, so the transaction can end right after.
    r = parse_record(std::string_view(static_cast<const char*>(v.mv_data), v.mv_size), meta_.geometry, *sk_, where);
  } catch (...) {
    mdb_txn_abort(txn);
    throw;
  }
  mdb_txn_abort(txn);
  require(r.word_slots.max().item<int64_t>() < meta_.words.size(), where, "word slot beyond the vocabulary");
  require(r.speaker < meta_.speakers.size(), where, "speaker index beyond the speaker vocabulary");
  return r;
}

Sample Dataset::sample(int split, int64_t i, const Vocab* vocab) const {
  return crop_record(record(split, i), meta_.geometry, vocab);
}

// ---------------------------------------------------------------------------------------------- writing

struct DatasetWriter::Env {
  MDB_env* env = nullptr;
  MDB_dbi meta = 0, split[kNumSplits] = {0, 0, 0};
  std::string final_dir, work_dir;
  bool finished = false;
  ~Env() {
    if (env) mdb_env_close(env);
    if (!finished && !work_dir.empty()) {
      try {
        remove_tree(work_dir);
      } catch (const Error&) {
        // Leaves a hidden ".<name>.<random>.partial" folder; never throws from a destructor.
      }
    }
  }
};

DatasetWriter::DatasetWriter(const std::string& dir, bool overwrite, int64_t map_size_bytes)
    : env_(std::make_unique<Env>()), dir_(dir) {
  std::error_code ec;
  if (fs::exists(fs::symlink_status(dir, ec))) {
    require(!fs::is_symlink(fs::symlink_status(dir, ec)), dir, "is a symlink: give the folder itself (a link is never replaced)");
    require(fs::is_directory(dir, ec), dir, "exists and is not a folder");
    bool empty = fs::is_empty(dir, ec);
    if (!empty) {
      require(overwrite, dir, "output folder is not empty (use --overwrite to replace a dataset)");
      require(fs::exists(fs::path(dir) / "data.mdb"), dir, "refusing to overwrite a folder that is not a dataset");
    }
  }
  // Build into a new hidden sibling folder (unpredictable name, created exclusively) and swap it in at
  // finish(), so no half-built dataset is ever visible.
  env_->final_dir = dir;
  env_->work_dir = make_temp_dir_for(dir);
  auto& e = *env_;
  check_lmdb(mdb_env_create(&e.env), dir, "cannot create LMDB environment");
  check_lmdb(mdb_env_set_maxdbs(e.env, 8), dir, "LMDB");
  check_lmdb(mdb_env_set_mapsize(e.env, size_t(map_size_bytes)), dir, "LMDB map size");
  check_lmdb(mdb_env_open(e.env, e.work_dir.c_str(), MDB_NOSYNC, 0644), dir, "cannot create dataset");
  MDB_txn* txn = nullptr;
  check_lmdb(mdb_txn_begin(e.env, nullptr, 0, &txn), dir, "LMDB");
  int rc = mdb_dbi_open(txn, kMetaKey, MDB_CREATE, &e.meta);
  for (int i = 0; i < kNumSplits && rc == MDB_SUCCESS; ++i) rc = mdb_dbi_open(txn, kSplitNames[i], MDB_CREATE, &e.split[i]);
  if (rc != MDB_SUCCESS) {
    mdb_txn_abort(txn);
    fail(dir, std::string("LMDB: ") + mdb_strerror(rc));
  }
  check_lmdb(mdb_txn_commit(txn), dir, "LMDB");
}

DatasetWriter::~DatasetWriter() = default;

void DatasetWriter::add(int split, const WindowRecord& r) {
  require(split >= 0 && split < kNumSplits, dir_, "bad split index");
  require(!env_->finished, dir_, "dataset already finished");
  pending_.emplace_back(split, serialize_record(r));
  pending_bytes_ += pending_.back().second.size();
  if (pending_bytes_ > (size_t(64) << 20)) flush();
}

void DatasetWriter::flush() {
  if (pending_.empty()) return;
  MDB_txn* txn = nullptr;
  check_lmdb(mdb_txn_begin(env_->env, nullptr, 0, &txn), dir_, "LMDB");
  for (auto& [split, bytes] : pending_) {
    const std::string key = key_of(counts_[size_t(split)]);
    MDB_val k{key.size(), const_cast<char*>(key.data())}, v{bytes.size(), bytes.data()};
    int rc = mdb_put(txn, env_->split[split], &k, &v, MDB_APPEND);
    if (rc != MDB_SUCCESS) {
      mdb_txn_abort(txn);
      fail(dir_, std::string("cannot write record: ") + mdb_strerror(rc) +
                     (rc == MDB_MAP_FULL ? " (dataset larger than the LMDB map size)" : ""));
    }
    ++counts_[size_t(split)];
  }
  check_lmdb(mdb_txn_commit(txn), dir_, "cannot commit records");
  pending_.clear();
  pending_bytes_ = 0;
}

void DatasetWriter::finish(DatasetMeta meta) {
  flush();
  meta.split_sizes = counts_;
  const std::string bytes = serialize_meta(meta);
  MDB_txn* txn = nullptr;
  check_lmdb(mdb_txn_begin(env_->env, nullptr, 0, &txn), dir_, "LMDB");
  MDB_val k{std::strlen(kMetaKey), const_cast<char*>(kMetaKey)}, v{bytes.size(), const_cast<char*>(bytes.data())};
  int rc = mdb_put(txn, env_->meta, &k, &v, 0);
  if (rc != MDB_SUCCESS) {
    mdb_txn_abort(txn);
    fail(dir_, std::string("cannot write metadata: ") + mdb_strerror(rc));
  }
  check_lmdb(mdb_txn_commit(txn), dir_, "cannot commit metadata");
  check_lmdb(mdb_env_sync(env_->env, 1), dir_, "cannot sync dataset");
  mdb_env_close(env_->env);
  env_->env = nullptr;
  std::error_code ec;
  fs::remove(fs::path(env_->work_dir) / "lock.mdb", ec);  // readers open lock-free
  // What the constructor checked may have changed since: only an empty folder or a dataset is replaced
  // (re-checked now, without following symlinks; replace_dir_atomic refuses a link in its place).
  if (fs::exists(fs::symlink_status(dir_, ec))) {
    require(fs::is_directory(fs::symlink_status(dir_, ec)), dir_, "is no longer a folder; the new dataset is not moved there");
    require(fs::is_empty(dir_, ec) || fs::exists(fs::path(dir_) / "data.mdb", ec), dir_,
            "is no longer empty or a dataset; the new dataset is not moved there");
  }
  replace_dir_atomic(env_->work_dir, dir_);
  env_->finished = true;
}

}  // namespace ha2g::data
