// Unit and end-to-end tests of data/ (store, filters, windows, splits, statistics, loader, synth) and
// text/vocab + text/embeddings.
#include <lmdb.h>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>

#include "audio/wav.h"
#include "common/atomic_file.h"
#include "common/error.h"
#include "data/build.h"
#include "data/filters.h"
#include "data/loader.h"
#include "data/store.h"
#include "data/synth.h"
#include "io/npy.h"
#include "io/safetensors.h"
#include "testing.h"
#include "tiny_dataset.h"
#include "text/embeddings.h"
#include "text/vocab.h"

using namespace ha2g;
using namespace ha2g::data;
namespace fs = std::filesystem;

namespace {

// A moving, upright (n, 43, 3) keypoint sequence around the mean pose: arms swing, so every filter passes.
torch::Tensor moving_keypoints(int64_t n, double fps, double amp = 0.15) {
  const Skeleton& sk = ted_expressive();
  auto mp = sk.mean_pose_tensor();
  auto kp = mp.unsqueeze(0).repeat({n, 1, 1}).clone();
  for (int64_t f = 0; f < n; ++f) {
    const double t = double(f) / fps;
    // Shift the left arm chain (elbow, wrist, fingers) and the right one in antiphase.
    for (int j = 4; j < 38; ++j) {
      const bool left = (j == 4 || j == 6 || (j >= 8 && j <= 22));
      const double s = amp * std::sin(2 * M_PI * 0.8 * t + (left ? 0 : 1.5));
      kp[f][j][2] += float(s);
      kp[f][j][1] -= float(0.5 * s);
    }
  }
  return kp;
}

WindowRecord make_record(int64_t seed) {
  const Skeleton& sk = ted_expressive();
  WindowGeometry g;
  torch::manual_seed(uint64_t(seed));
  WindowRecord r;
  r.keypoints = moving_keypoints(g.window_frames, 15.0);
  r.dir_vec = normalize_dir_vec(keypoints_to_dir_vec(r.keypoints, sk).flatten(1), sk).to(torch::kFloat32);
  r.audio = (torch::rand({g.window_audio}) * 0.2 - 0.1).to(torch::kFloat16);
  r.mel = (torch::rand({g.n_mels, g.window_spec}) * -80).to(torch::kFloat16);
  r.word_slots = torch::zeros({g.n_poses}, torch::kInt64);
  r.word_slots[seed % g.n_poses] = 4 + seed % 3;
  r.speaker = 1 + seed % 2;
  r.vid = "vid" + std::to_string(seed % 2);
  r.clip = "clip" + std::to_string(seed);
  r.clip_index = seed;
  r.start_frame = 10 * seed;
  r.end_frame = r.start_frame + g.window_frames;
  r.start_time = double(r.start_frame) / 15.0;
  r.end_time = double(r.end_frame) / 15.0;
  r.words = {{"hello", r.start_time + 0.1, r.start_time + 0.4}, {"world", r.start_time + 1.0, r.start_time + 1.3}};
  return r;
}

DatasetMeta make_meta() {
  DatasetMeta m = test::skeleton_meta(ted_expressive());
  for (const char* w : {"hello", "world", "again"}) m.words.add(w);
  m.speakers.add("vid0");
  m.speakers.add("vid1");
  return m;
}

// A dataset of `n_train` + 3 val records written directly.
std::string make_store(const std::string& tag, int64_t n_train) {
  const std::string dir = test::temp_dir(tag) + "/ds";
  DatasetWriter w(dir, false);
  for (int64_t i = 0; i < n_train; ++i) w.add(0, make_record(i));
  for (int64_t i = 0; i < 3; ++i) w.add(1, make_record(100 + i));
  w.finish(make_meta());
  return dir;
}

void write_noise_wav(const std::string& path, double seconds, uint64_t seed) {
  std::mt19937 rng(static_cast<uint32_t>(seed));
  std::uniform_real_distribution<float> u(-0.3f, 0.3f);
  std::vector<float> a(size_t(seconds * 16000));
  for (size_t i = 0; i < a.size(); ++i) a[i] = u(rng) * float(0.5 + 0.5 * std::sin(double(i) / 3000.0));
  write_wav(path, a, 16000);
}

}  // namespace

// ------------------------------------------------------------------------------------------------ vocab

TEST(Vocab, SpecialsAndFirstSeenOrder) {
  Vocab v;
  EXPECT_EQ(v.size(), 4);
  EXPECT_EQ(v.word(0), "<PAD>");
  EXPECT_EQ(v.word(3), "<UNK>");
  EXPECT_EQ(v.add("b"), 4);
  EXPECT_EQ(v.add("a"), 5);
  EXPECT_EQ(v.add("b"), 4);
  EXPECT_EQ(v.index("zzz"), Vocab::kUnk);
  Vocab s(Vocab::Kind::kSpeakers);
  EXPECT_EQ(s.add("vid_a"), 1);  // speakers start at 1
  EXPECT_EQ(s.index("nobody"), 0);
  auto back = Vocab::from_json(v.to_json(), "t");
  EXPECT_TRUE(back == v);
  EXPECT_THROW(Vocab::from_json(nlohmann::json{{"kind", "words"}, {"words", {"<PAD>", "x"}}}, "t"), Error);
  EXPECT_THROW(Vocab::from_json(nlohmann::json{{"kind", "words"}, {"words", {"<PAD>", "<SOS>", "<EOS>", "<UNK>", "a", "a"}}}, "t"),
               Error);
  EXPECT_THROW(v.word(99), Error);
}

// ------------------------------------------------------------------------------------------------ records

TEST(Store, RecordRoundTripAndValidation) {
  const Skeleton& sk = ted_expressive();
  WindowGeometry g;
  WindowRecord r = make_record(3);
  std::string bytes = serialize_record(r);
  WindowRecord b = parse_record(bytes, g, sk, "rec");
  EXPECT_TRUE(torch::equal(b.dir_vec, r.dir_vec));
  EXPECT_TRUE(torch::equal(b.keypoints, r.keypoints));
  EXPECT_TRUE(torch::equal(b.audio, r.audio));
  EXPECT_TRUE(torch::equal(b.mel, r.mel));
  EXPECT_TRUE(torch::equal(b.word_slots, r.word_slots));
  EXPECT_EQ(b.speaker, r.speaker);
  EXPECT_EQ(b.vid, r.vid);
  EXPECT_EQ(b.start_frame, r.start_frame);
  EXPECT_DOUBLE_EQ(b.start_time, r.start_time);
  ASSERT_EQ(b.words.size(), 2u);
  EXPECT_EQ(b.words[1].text, "world");
  // Corruptions: truncation, wrong shape, NaN, bad metadata.
  EXPECT_THROW(parse_record(bytes.substr(0, bytes.size() / 2), g, sk, "rec"), Error);
  WindowRecord bad = r;
  bad.mel = torch::zeros({128, 70}, torch::kFloat16);
  EXPECT_THROW(parse_record(serialize_record(bad), g, sk, "rec"), Error);
  bad = r;
  bad.dir_vec = r.dir_vec.clone();
  bad.dir_vec[0][0] = NAN;
  EXPECT_THROW(parse_record(serialize_record(bad), g, sk, "rec"), Error);
  bad = r;
  bad.end_time = bad.start_time;
  EXPECT_THROW(parse_record(serialize_record(bad), g, sk, "rec"), Error);
  try {
    parse_record("garbage", g, sk, "ds (train record 7)");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("train record 7"), std::string::npos) << e.what();
  }
}

TEST(Store, CropToModelSizes) {
  WindowGeometry g;
  WindowRecord r = make_record(5);
  Sample s = crop_record(r, g);
  EXPECT_EQ(s.poses.sizes().vec(), (std::vector<int64_t>{34, 126}));
  EXPECT_EQ(s.mel.sizes().vec(), (std::vector<int64_t>{128, 70}));
  EXPECT_EQ(s.mel.scalar_type(), torch::kFloat32);
  EXPECT_EQ(s.audio.sizes().vec(), (std::vector<int64_t>{36267}));
  EXPECT_TRUE(torch::equal(s.poses, r.dir_vec.slice(0, 0, 34)));
  EXPECT_TRUE(torch::equal(s.audio, r.audio.slice(0, 0, 36267).to(torch::kFloat32)));
  EXPECT_NEAR(s.end_time - s.start_time, 34.0 / 15.0, 1e-12);
  // Short audio is padded with numpy's 'symmetric' mode: [a b c] → [a b c c b a a …].
  r.audio = torch::tensor({1.f, 2.f, 3.f});
  WindowGeometry g2 = g;
  g2.window_audio = 3;
  g2.audio_samples = 8;
  s = crop_record(r, g2);
  EXPECT_TRUE(torch::equal(s.audio, torch::tensor({1.f, 2.f, 3.f, 3.f, 2.f, 1.f, 1.f, 2.f})));
  // Word slots: frame_duration = (t_end − t0)·(34/42)/34 = 1/15 s; "hello" at +0.1 s → slot 1.
  Vocab v;
  v.add("hello");
  v.add("world");
  s = crop_record(make_record(5), g, &v);
  EXPECT_EQ(s.words[1].item<int64_t>(), 4);
  EXPECT_EQ(s.words[15].item<int64_t>(), 5);  // 1.0 s → floor(15.000…) = 15 (or 14 by rounding)
  EXPECT_EQ(s.words.sum().item<int64_t>(), 9);
}

TEST(Store, WordSlotsRules) {
  Vocab v;
  v.add("a");
  v.add("b");
  WindowRecord r;
  r.start_time = 0.0;
  r.end_time = 42.0 / 15.0;  // the 42-frame window; the slots cover its 34-frame crop
  r.words = {{"a", -0.5, 0.2}, {"b", 0.05, 0.1}, {"zz", 0.2, 0.3}, {"a", 5.0, 5.1}};
  auto s = window_word_slots(r, WindowGeometry{}, v);
  // "a" began before t0 → slot 0; "b" also lands in slot 0 and overwrites it; "zz" is UNK in slot 3.
  EXPECT_EQ(s[0].item<int64_t>(), 5);
  EXPECT_EQ(s[3].item<int64_t>(), Vocab::kUnk);
  EXPECT_EQ((s != 0).sum().item<int64_t>(), 2);  // the word at 5 s is beyond slot 33
}

// ------------------------------------------------------------------------------------------------ filters

TEST(Filters, PublishedWindowChecks) {
  const Skeleton& sk = ted_expressive();
  WindowFilterOptions o;
  WindowDiagnostics d;
  EXPECT_EQ(filter_window(moving_keypoints(34, 15), sk.mean_pose, sk, o, &d), WindowVerdict::kPass);
  EXPECT_GT(d.wrist_var_left, o.wrist_var);
  // The mean pose itself: "pose".
  auto still_mean = sk.mean_pose_tensor().unsqueeze(0).repeat({34, 1, 1});
  EXPECT_EQ(filter_window(still_mean, sk.mean_pose, sk, o, &d), WindowVerdict::kPose);
  EXPECT_NEAR(d.pose_diff, 0.0, 1e-7);
  // A static pose far from the mean: "motion".
  auto far = still_mean + 0.1;
  EXPECT_EQ(filter_window(far, sk.mean_pose, sk, o), WindowVerdict::kMotion);
  // Tilted spine (45°): "spine angle".
  auto tilt = moving_keypoints(34, 15);
  for (int64_t f = 0; f < 34; ++f) {
    auto sp = tilt[f][0];
    tilt[f][1] = sp + torch::tensor({0.2f, -0.2f, 0.f});
  }
  EXPECT_EQ(filter_window(tilt, sk.mean_pose, sk, o, &d), WindowVerdict::kSpineAngle);
  EXPECT_NEAR(d.spine_max_deg, 45.0, 1e-4);
  o.enabled = false;
  EXPECT_EQ(filter_window(tilt, sk.mean_pose, sk, o), WindowVerdict::kPass);
  EXPECT_THROW(filter_window(torch::zeros({34, 10, 3}), sk.mean_pose, sk, o), Error);
}

TEST(Filters, ClipChecks) {
  const Skeleton& sk = ted_expressive();
  ClipFilterOptions o;
  EXPECT_EQ(filter_clip(moving_keypoints(100, 25), 25, sk, o), ClipVerdict::kPass);
  EXPECT_EQ(filter_clip(moving_keypoints(50, 25), 25, sk, o), ClipVerdict::kTooShort);
  auto nan = moving_keypoints(100, 25);
  nan.slice(0, 0, 60)[0][5][1] = NAN;
  for (int64_t f = 0; f < 60; ++f) nan[f][5][1] = NAN;
  EXPECT_EQ(filter_clip(nan, 25, sk, o), ClipVerdict::kMissingJoints);
  EXPECT_EQ(filter_clip(sk.mean_pose_tensor().unsqueeze(0).repeat({100, 1, 1}), 25, sk, o), ClipVerdict::kStill);
}

TEST(Filters, MotionFilterFixture) {
  HA2G_REQUIRE_SHARED("parity/motion_filter.safetensors");
  auto f = load_safetensors(test::shared_dir() + "/parity/motion_filter.safetensors");
  const Skeleton& sk = ted_expressive();
  auto w = f.at("in.windows");
  auto verdict = f.at("out.verdict");
  auto diag = f.at("out.diagnostics");
  for (int64_t i = 0; i < w.size(0); ++i) {
    WindowDiagnostics d;
    EXPECT_EQ(int64_t(filter_window(w[i], sk.mean_pose, sk, {}, &d)), verdict[i].item<int64_t>()) << "window " << i;
    EXPECT_NEAR(d.pose_diff, diag[i][0].item<double>(), 1e-9);
    EXPECT_NEAR(d.spine_max_deg, diag[i][1].item<double>(), 1e-9);
    EXPECT_NEAR(d.spine_mean_deg, diag[i][2].item<double>(), 1e-9);
    EXPECT_NEAR(d.wrist_var_left, diag[i][3].item<double>(), 1e-9);
    EXPECT_NEAR(d.wrist_var_right, diag[i][4].item<double>(), 1e-9);
  }
}

// ------------------------------------------------------------------------------------------------ windows, splits

TEST(Build, WindowCountsSplitsAndWords) {
  for (int64_t K : {0, 41, 42, 43, 51, 52, 100, 1000})
    EXPECT_EQ(num_windows(K, 42, 10), K < 42 ? 0 : int64_t(std::floor(double(K - 42) / 10)) + 1) << K;
  EXPECT_EQ(num_windows(52, 42, 10), 2);
  BuildOptions o;
  EXPECT_EQ(split_of_clip(0, o), 0);
  EXPECT_EQ(split_of_clip(8, o), 1);
  EXPECT_EQ(split_of_clip(9, o), 2);
  EXPECT_EQ(split_of_clip(18, o), 1);
  EXPECT_EQ(split_of_clip(19, o), 2);
  EXPECT_EQ(split_of_clip(20, o), 0);
  std::vector<WindowRecord::Word> w{{"a", 0, 1}, {"b", 1, 2}, {"c", 2, 3}, {"d", 3, 4}};
  auto r = words_in_range(w, 1.0, 3.0);  // end <= t0 skipped, start >= t1 stops
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0].text, "b");
  EXPECT_EQ(r[1].text, "c");
  auto x = torch::arange(5, torch::kFloat32);
  EXPECT_TRUE(torch::equal(slice_symmetric(x, 3, 5), torch::tensor({3.f, 4.f, 4.f, 3.f, 2.f})));
  EXPECT_TRUE(torch::equal(slice_symmetric(x, 1, 3), torch::tensor({1.f, 2.f, 3.f})));
}

TEST(Build, StatisticsAccumulator) {
  const Skeleton& sk = ted_expressive();
  StatsAccumulator acc(sk);
  EXPECT_THROW(acc.finish(), Error);
  auto a = moving_keypoints(20, 15), b = moving_keypoints(30, 15, 0.05);
  auto withnan = b.clone();
  withnan[0][0][0] = NAN;  // skipped frame
  acc.add_frames(a);
  acc.add_frames(withnan);
  auto all = torch::cat({a, b.slice(0, 1)}).to(torch::kFloat64);
  Statistics s = acc.finish();
  EXPECT_EQ(s.n_frames, 49);
  auto mp = all.mean(0).flatten();
  for (int k = 0; k < 129; ++k) EXPECT_NEAR(s.mean_pose[size_t(k)], mp[k].item<double>(), 1e-6);
  auto md = keypoints_to_dir_vec(all.to(torch::kFloat32), sk).to(torch::kFloat64).mean(0).flatten();
  for (int k = 0; k < 126; ++k) EXPECT_NEAR(s.mean_dir_vec[size_t(k)], md[k].item<double>(), 1e-6);
  // Angle statistics over 34-frame windows: mean, population variance, mean |Δ|.
  auto w1 = moving_keypoints(34, 15), w2 = moving_keypoints(34, 15, 0.05);
  acc.add_window(w1);
  acc.add_window(w2);
  s = acc.finish();
  auto ang = torch::stack({joint_angles(keypoints_to_dir_vec(w1, sk).flatten(1), sk),
                           joint_angles(keypoints_to_dir_vec(w2, sk).flatten(1), sk)}).to(torch::kFloat64);
  auto flat = ang.reshape({-1, ang.size(-1)});
  auto change = (ang.slice(1, 1) - ang.slice(1, 0, 33)).abs().reshape({-1, ang.size(-1)}).mean(0);
  for (int k = 0; k < 41; ++k) {
    EXPECT_NEAR(s.avg_angle[size_t(k)], flat.mean(0)[k].item<double>(), 1e-6);
    EXPECT_NEAR(s.var_angle[size_t(k)], flat.var(0, false)[k].item<double>(), 1e-6);
    EXPECT_NEAR(s.change_angle[size_t(k)], change[k].item<double>(), 1e-6);
  }
  EXPECT_EQ(s.n_windows, 2);
}

// ------------------------------------------------------------------------------------------------ store + loader

TEST(Store, WriteOpenReadAndLoaderDeterminism) {
  const std::string dir = make_store("loader", 23);
  auto ds = Dataset::open(dir);
  EXPECT_EQ(ds->size("train"), 23);
  EXPECT_EQ(ds->size("val"), 3);
  EXPECT_EQ(ds->size("test"), 0);
  EXPECT_EQ(ds->meta().words.size(), 7);
  WindowRecord r = ds->record(0, 7);
  EXPECT_TRUE(torch::equal(r.mel, make_record(7).mel));
  EXPECT_THROW(ds->record(0, 23), Error);
  EXPECT_THROW(ds->record(2, 0), Error);

  LoaderOptions o;
  o.batch_size = 5;
  o.seed = 42;
  o.workers = 3;
  o.prefetch = 2;
  Loader a(ds, o);
  EXPECT_EQ(a.num_batches(), 4);  // 23 / 5, last partial batch dropped
  o.workers = 0;
  Loader b(ds, o);
  std::vector<int64_t> order_a, order_b;
  for (int epoch = 0; epoch < 2; ++epoch) {
    a.start_epoch(epoch);
    b.start_epoch(epoch);
    int n = 0;
    while (auto x = a.next()) {
      auto y = b.next();
      ASSERT_TRUE(y.has_value());
      EXPECT_EQ(x->index, y->index);
      EXPECT_TRUE(torch::equal(x->poses, y->poses));
      EXPECT_EQ(x->poses.sizes().vec(), (std::vector<int64_t>{5, 34, 126}));
      EXPECT_EQ(x->mel.sizes().vec(), (std::vector<int64_t>{5, 128, 70}));
      EXPECT_EQ(x->audio.sizes().vec(), (std::vector<int64_t>{5, 36267}));
      EXPECT_EQ(x->words.scalar_type(), torch::kInt64);
      EXPECT_EQ(x->speaker.sizes().vec(), (std::vector<int64_t>{5}));
      EXPECT_EQ(x->keypoints.sizes().vec(), (std::vector<int64_t>{5, 34, 43, 3}));
      for (int64_t i = 0; i < x->size(); ++i) {
        EXPECT_EQ(x->speaker[i].item<int64_t>(), 1 + x->index[size_t(i)] % 2);
        if (epoch == 0) order_a.push_back(x->index[size_t(i)]);
        else order_b.push_back(x->index[size_t(i)]);
      }
      ++n;
    }
    EXPECT_FALSE(b.next().has_value());
    EXPECT_EQ(n, 4);
  }
  EXPECT_NE(order_a, order_b);  // reshuffled per epoch
  std::set<int64_t> uniq(order_a.begin(), order_a.end());
  EXPECT_EQ(uniq.size(), 20u);
  // No shuffle, keep the tail: records in order.
  o.shuffle = false;
  o.drop_last = false;
  o.split = "val";
  Loader c(ds, o);
  auto x = c.next();
  ASSERT_TRUE(x.has_value());
  EXPECT_EQ(x->index, (std::vector<int64_t>{0, 1, 2}));
  EXPECT_THROW(Loader(ds, LoaderOptions{.split = "nope"}), Error);
}

TEST(Store, CorruptDatasetIsAnError) {
  const std::string dir = make_store("corrupt", 4);
  // Overwrite record 2 of train with garbage through LMDB itself.
  {
    MDB_env* env = nullptr;
    ASSERT_EQ(mdb_env_create(&env), 0);
    mdb_env_set_maxdbs(env, 8);
    ASSERT_EQ(mdb_env_open(env, dir.c_str(), 0, 0644), 0);
    MDB_txn* txn;
    ASSERT_EQ(mdb_txn_begin(env, nullptr, 0, &txn), 0);
    MDB_dbi dbi;
    ASSERT_EQ(mdb_dbi_open(txn, "train", 0, &dbi), 0);
    std::string key(8, '\0');
    key[7] = 2;
    std::string junk = "definitely not safetensors";
    MDB_val k{key.size(), key.data()}, v{junk.size(), junk.data()};
    ASSERT_EQ(mdb_put(txn, dbi, &k, &v, 0), 0);
    ASSERT_EQ(mdb_txn_commit(txn), 0);
    mdb_env_close(env);
  }
  auto ds = Dataset::open(dir);
  EXPECT_NO_THROW(ds->record(0, 1));
  try {
    ds->record(0, 2);
    FAIL() << "corrupt record accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("train record 2"), std::string::npos) << e.what();
  }
  LoaderOptions o;
  o.batch_size = 2;
  o.shuffle = false;
  o.workers = 2;
  Loader l(ds, o);
  EXPECT_NO_THROW(l.next());
  EXPECT_THROW(l.next(), Error);  // the worker's error comes out of next()
  // A damaged file and a folder that is no dataset.
  {
    std::fstream f(dir + "/data.mdb", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(0);
    std::string zeros(8192, '\0');
    f.write(zeros.data(), std::streamsize(zeros.size()));
  }
  EXPECT_THROW(Dataset::open(dir), Error);
  EXPECT_THROW(Dataset::open(test::temp_dir("empty")), Error);
}

// ------------------------------------------------------------------------------------------------ embeddings

TEST(Embeddings, VecFileAndRandomInit) {
  const std::string dir = test::temp_dir("emb");
  Vocab v;
  v.add("cat");
  v.add("dog");
  v.add("emu");
  {
    std::ofstream f(dir + "/ok.vec");
    f << "3 4\ncat 1 2 3 4\nbird 0 0 0 0\ndog -1 -2 -3 -4.5\n";
  }
  EmbeddingReport rep;
  auto w = load_word_embeddings(dir + "/ok.vec", v, 4, 7, &rep);
  EXPECT_EQ(w.sizes().vec(), (std::vector<int64_t>{7, 4}));
  EXPECT_TRUE(torch::equal(w[4], torch::tensor({1.f, 2.f, 3.f, 4.f})));
  EXPECT_TRUE(torch::equal(w[5], torch::tensor({-1.f, -2.f, -3.f, -4.5f})));
  EXPECT_EQ(rep.found, 2);
  EXPECT_EQ(rep.random, 5);
  EXPECT_EQ(rep.file_words, 3);
  auto r = random_word_embeddings(v, 4, 7);
  EXPECT_TRUE(torch::equal(w[6], r[6]));  // missing words keep the seeded random init
  auto bad = [&](const std::string& content) {
    std::ofstream f(dir + "/bad.vec");
    f << content;
    f.close();
    EXPECT_THROW(load_word_embeddings(dir + "/bad.vec", v, 4, 0), Error) << content;
  };
  bad("");
  bad("3\ncat 1 2 3 4\n");
  bad("2 5\ncat 1 2 3 4 5\ndog 1 2 3 4 5\n");  // wrong dim
  bad("2 4\ncat 1 2 3\ndog 1 2 3 4\n");        // short row
  bad("2 4\ncat 1 2 3 4 5\ndog 1 2 3 4\n");    // long row
  bad("3 4\ncat 1 2 3 4\ndog 1 2 3 4\n");      // truncated
  bad("1 4\ncat 1 2 nan 4\n");
  bad("1 4\ncat 1 2 3 4\ndog 1 2 3 4\n");      // more rows than declared
  EXPECT_THROW(load_word_embeddings(dir + "/missing.vec", v, 4, 0), Error);
  Vocab big;
  for (int i = 0; i < 2000; ++i) big.add("w" + std::to_string(i));
  auto rw = random_word_embeddings(big, 300, 1);
  EXPECT_NEAR(rw.std().item<double>(), 1.0 / std::sqrt(300.0), 2e-3);
  EXPECT_NEAR(rw.mean().item<double>(), 0.0, 2e-3);
}

// ------------------------------------------------------------------------------------------------ build end to end

TEST(Build, FromClipsWithBadInputs) {
  const std::string dir = test::temp_dir("build_clips");
  const std::string clips = dir + "/clips";
  fs::create_directories(clips);
  std::vector<ClipSpec> specs;
  auto add = [&](const std::string& name, int64_t frames, double audio_s, bool nan, bool words, const std::string& video) {
    auto kp = moving_keypoints(frames, 25);
    if (nan)
      for (int64_t f = 0; f < frames * 2 / 3; ++f) kp[f][9][0] = NAN;
    save_npy(clips + "/" + name + ".npy", kp);
    write_noise_wav(clips + "/" + name + ".wav", audio_s, uint64_t(frames));
    ClipSpec c;
    c.name = name;
    c.audio = name + ".wav";
    c.keypoints = name + ".npy";
    c.fps = 25;
    c.video = video;
    c.speaker = video;
    c.inline_words = true;
    if (words)
      for (double t = 0.1; t < double(frames) / 25; t += 0.4) c.words.push_back({t < 1 ? "Hello," : "world", t, t + 0.3});
    specs.push_back(c);
  };
  add("good0", 200, 8.0, false, true, "v1");   // 8 s → 120 frames at 15 fps → floor(78/10)+1 = 8 windows
  add("nan", 200, 8.0, true, true, "v1");
  add("short_audio", 200, 4.0, false, true, "v1");
  add("nowords", 200, 8.0, false, false, "v1");
  add("tiny", 50, 2.0, false, true, "v1");
  for (int i = 5; i < 10; ++i) add("more" + std::to_string(i), 150, 6.0, false, true, "v1");  // 6 s → 90 → 5 windows
  write_manifest(clips, specs);
  BuildOptions o;
  o.progress = false;
  o.resampler = "soxr_hq";
  auto rep = build_dataset(clips, dir + "/ds", o);
  EXPECT_EQ(rep["rejected_clips"].value("missing joints", 0), 1) << rep.dump();
  EXPECT_EQ(rep["rejected_clips"].value("audio length mismatch", 0), 1) << rep.dump();
  EXPECT_EQ(rep["rejected_clips"].value("no words", 0), 1) << rep.dump();
  EXPECT_EQ(rep["rejected_clips"].value("too short", 0), 1) << rep.dump();
  EXPECT_EQ(rep["windows"].value("total", 0), 8 + 5 * 5) << rep.dump();
  auto ds = Dataset::open(dir + "/ds");
  // clip index within v1: good0 0 … more8 8 (val), more9 9 (test).
  EXPECT_EQ(ds->size("val"), 5);
  EXPECT_EQ(ds->size("test"), 5);
  EXPECT_EQ(ds->size("train"), 8 + 3 * 5);
  const auto& m = ds->meta();
  EXPECT_EQ(m.words.word(4), "hello");  // normalized, first seen
  EXPECT_EQ(m.words.word(5), "world");
  EXPECT_EQ(m.speakers.index("v1"), 1);
  EXPECT_EQ(m.stats.n_windows, 8 + 3 * 5);
  Sample s = ds->sample(0, 0);
  EXPECT_EQ(s.words[1].item<int64_t>(), 4);  // "hello" at 0.1 s → slot 1
  EXPECT_EQ(s.speaker, 1);
  // Stored dir vecs are normalized with the published mean.
  auto raw = keypoints_to_dir_vec(s.keypoints, ted_expressive()).flatten(1);
  EXPECT_LT((normalize_dir_vec(raw, ted_expressive()) - s.poses).abs().max().item<double>(), 1e-5);
  // A second build into the same folder needs --overwrite.
  EXPECT_THROW(build_dataset(clips, dir + "/ds", o), Error);
  o.overwrite = true;
  EXPECT_NO_THROW(build_dataset(clips, dir + "/ds", o));
  // Manifest errors name the line.
  std::ofstream(clips + "/clips.jsonl", std::ios::app) << "{\"name\": \"x\"}\n";
  try {
    build_dataset(clips, dir + "/ds2", o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("clips.jsonl:11"), std::string::npos) << e.what();
  }
}

TEST(Synth, GesturesAreDeterministicAndPassFilters) {
  const Skeleton& sk = ted_expressive();
  std::vector<Word> words;
  for (double t = 0.3; t < 9.5; t += 0.33) words.push_back({"w", t, t + 0.25});
  std::vector<float> audio(10 * 16000, 0.1f);
  auto st = speaker_style(1, 3);
  auto a = synth_gestures(audio, 16000, words, 10.0, 25, st, 9);
  auto b = synth_gestures(audio, 16000, words, 10.0, 25, st, 9);
  EXPECT_TRUE(torch::equal(a, b));
  EXPECT_EQ(a.sizes().vec(), (std::vector<int64_t>{250, 43, 3}));
  // Bone lengths are the skeleton's.
  auto dv = a[10].index_select(0, torch::tensor({1})) - a[10].index_select(0, torch::tensor({0}));
  EXPECT_NEAR(dv.norm().item<double>(), sk.bones[0].length, 1e-5);
  auto kp = resample_pose_seq(a, 10.0);
  int pass = 0, total = 0;
  for (int64_t s = 0; s + 42 <= kp.size(0); s += 10, ++total)
    pass += filter_window(kp.narrow(0, s, 42), sk.mean_pose, sk, {}) == WindowVerdict::kPass;
  EXPECT_GE(pass, total * 8 / 10) << pass << "/" << total;
}

TEST(Synth, CorpusBuildsEndToEnd) {
  const std::string dir = test::temp_dir("synth");
  SynthOptions so;
  so.minutes = 0.5;
  so.speakers = 2;
  so.seed = 11;
  so.progress = false;
  SynthReport rep;
  try {
    rep = synth_corpus(dir + "/clips", so);
  } catch (const Error& e) {
    if (std::string(e.what()).find("espeak") != std::string::npos) GTEST_SKIP() << e.what();
    throw;
  }
  EXPECT_GE(rep.clips, 2);
  EXPECT_GE(rep.seconds, 29.0);
  BuildOptions o;
  o.progress = false;
  o.resampler = "soxr_hq";
  auto br = build_dataset(dir + "/clips", dir + "/ds", o);
  auto ds = Dataset::open(dir + "/ds");
  const int64_t stored = ds->size("train") + ds->size("val") + ds->size("test");
  const int64_t total = br["windows"]["total"].get<int64_t>();
  EXPECT_GE(stored, total * 7 / 10) << br.dump();  // the synthetic gestures mostly pass the published filters
  EXPECT_EQ(ds->meta().speakers.size(), 3);
  EXPECT_GT(ds->meta().words.size(), 20);
  LoaderOptions lo;
  lo.batch_size = 4;
  Loader l(ds, lo);
  auto b = l.next();
  ASSERT_TRUE(b.has_value());
  EXPECT_EQ(b->mel.sizes().vec(), (std::vector<int64_t>{4, 128, 70}));
  EXPECT_LE(b->mel.max().item<double>(), 0.0);
  EXPECT_GE(b->mel.min().item<double>(), -80.0);
  EXPECT_GT((b->words != 0).sum().item<int64_t>(), 8);
  // Same seed, same corpus: exactly so from a fresh process (espeak-ng carries a little state from one
  // utterance to the next inside a process, shifting audio lengths by a few samples), so in-process
  // runs are compared with a tolerance and the CLI is compared exactly.
  SynthOptions so2 = so;
  so2.minutes = 0.1;
  synth_corpus(dir + "/c1", so2);
  synth_corpus(dir + "/c2", so2);
  auto m1 = read_manifest(dir + "/c1"), m2 = read_manifest(dir + "/c2");
  ASSERT_EQ(m1.size(), m2.size());
  for (size_t i = 0; i < m1.size(); ++i) {
    ASSERT_EQ(m1[i].words.size(), m2[i].words.size());
    for (size_t k = 0; k < m1[i].words.size(); ++k) {
      EXPECT_EQ(m1[i].words[k].text, m2[i].words[k].text);
      EXPECT_NEAR(m1[i].words[k].start, m2[i].words[k].start, 0.02);
    }
  }
  const std::string exe = test::binary_dir() + "/ha2g";
  if (!fs::exists(exe)) GTEST_SKIP() << "ha2g not built: CLI determinism not checked";
  std::string out;
  for (const char* d : {"/cli1", "/cli2"})
    ASSERT_EQ(test::run(exe + " dataset synth --out " + dir + d + " --minutes 0.1 --speakers 2 --seed 5 --clips-only -q", &out), 0) << out;
  EXPECT_TRUE(read_file(dir + "/cli1/clips/clips.jsonl") == read_file(dir + "/cli2/clips/clips.jsonl"));
  EXPECT_TRUE(read_file(dir + "/cli1/clips/spk0_000.npy") == read_file(dir + "/cli2/clips/spk0_000.npy"));
  EXPECT_TRUE(read_file(dir + "/cli1/clips/spk0_000.wav") == read_file(dir + "/cli2/clips/spk0_000.wav"));
  ASSERT_EQ(test::run(exe + " dataset build -q --resampler soxr_hq --clips " + dir + "/cli1/clips --out " + dir + "/cli1/ds", &out), 0) << out;
  EXPECT_NE(out.find("rejected windows"), std::string::npos) << out;
  ASSERT_EQ(test::run(exe + " dataset info " + dir + "/cli1/ds", &out), 0) << out;
  EXPECT_NE(out.find("windows: train"), std::string::npos) << out;
  EXPECT_NE(out.find("mean_dir_vec"), std::string::npos) << out;
  EXPECT_NE(test::run(exe + " dataset info " + dir + "/cli1/clips", &out), 0);
  EXPECT_EQ(out.rfind("error: ", 0), 0u) << out;
}
