// Tests of src/infer: block-wise log-mel, the chunk plan, long-audio parity with the published
// generate_gestures_hierarchy, generation edge cases (silence, short audio, bad ids/seeds) and the
// generate pipeline end to end (outputs, unwritable folder, default model lookup).
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <fstream>
#include <random>

#include "audio/features.h"
#include "audio/wav.h"
#include "common/atomic_file.h"
#include "common/error.h"
#include "infer/generate.h"
#include "modelfile/model_file.h"
#include "app/pipeline.h"
#include "parity/parity.h"
#include "render/motion.h"
#include "testing.h"

namespace fs = std::filesystem;
using namespace ha2g;

namespace {

std::vector<float> speechlike(int64_t n, uint32_t seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> nd(0.f, 0.05f);
  std::vector<float> x(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) {
    double t = double(i) / 16000;
    x[size_t(i)] = float(0.3 * std::sin(2 * M_PI * 180 * t) * (0.5 + 0.5 * std::sin(2 * M_PI * 3 * t))) + nd(rng);
  }
  return x;
}

ModelConfig tiny_config() {
  ModelConfig c;
  c.hidden_size = 16;
  c.n_layers = 1;
  c.dropout_prob = 0;
  c.n_words = 12;
  c.n_speakers = 5;
  return c;
}

HA2GModel tiny_model() {
  torch::manual_seed(3);
  HA2GModel m(tiny_config());
  m->eval();
  return m;
}

}  // namespace

TEST(InferMel, BlockwiseEqualsWholeInput) {
  auto x = speechlike(16000 * 7 + 123);
  MelOptions o;
  o.float16_output = true;
  torch::Tensor whole = log_mel_db(x, o);
  for (int64_t block : {37, 100, 2048}) {
    torch::Tensor b = log_mel_db_blockwise(x.data(), int64_t(x.size()), o, block);
    ASSERT_EQ(b.sizes(), whole.sizes());
    EXPECT_TRUE(torch::equal(b, whole)) << "block " << block << " max diff "
                                        << (b - whole).abs().max().item<double>();
  }
}

TEST(InferMel, StreamEqualsBlockwiseWithoutHoldingTheSignal) {
  // Lengths around the block edges (the last block folds in a tail of < 4 frames) and reads of every size.
  for (int64_t n : {int64_t(700), int64_t(16000 * 3 + 77), int64_t((100 + 3) * 512), int64_t((100 + 3) * 512 - 1),
                    int64_t((200 + 4) * 512 + 5), int64_t(16000 * 7 + 123)})
    for (bool f16 : {true, false})
      for (int64_t step : {int64_t(1000), int64_t(65536), int64_t(1) << 20}) {
        auto x = speechlike(n);
        MelOptions o;
        o.float16_output = f16;
        const int64_t block = 100;
        torch::Tensor want = log_mel_db_blockwise(x.data(), n, o, block);
        int64_t pos = 0, got_n = -1;
        SampleSource src = [&](float* dst, int64_t max) {
          const int64_t k = std::min({max, step, n - pos});
          std::copy(x.begin() + pos, x.begin() + pos + k, dst);
          pos += k;
          return k;
        };
        torch::Tensor got = log_mel_db_stream(src, o, &got_n, block);
        EXPECT_EQ(got_n, n);
        EXPECT_EQ(got.scalar_type(), f16 ? torch::kHalf : torch::kFloat32);
        ASSERT_EQ(got.sizes(), want.sizes()) << n;
        EXPECT_TRUE(torch::equal(got.to(torch::kFloat32), want)) << "n " << n << " f16 " << f16 << " step " << step;
      }
  SampleSource empty = [](float*, int64_t) { return int64_t(0); };
  EXPECT_THROW(log_mel_db_stream(empty, MelOptions{}), Error);
}

// The spool (scratch file or memory) gives log_mel_db_stream's values for any range of frames, and its
// floor; without a usable temp folder it falls back to memory.
TEST(InferMel, SpoolGivesTheStreamsValuesForAnyRange) {
  for (int64_t n : {int64_t(700), int64_t(16000 * 5 + 77), int64_t((100 + 3) * 512 - 1)})
    for (bool f16 : {true, false})
      for (double top_db : {80.0, -1.0}) {
        auto x = speechlike(n);
        MelOptions o;
        o.float16_output = f16;
        o.top_db = top_db;
        const torch::Tensor want = log_mel_db_blockwise(x.data(), n, o, 100);
        for (auto where : {LogMelSpool::Storage::kScratchFile, LogMelSpool::Storage::kMemory}) {
          const LogMelSpool spool(samples_from_memory(x.data(), n), o, 100, where);
          SCOPED_TRACE("n " + std::to_string(n) + " f16 " + std::to_string(f16) + " top_db " + std::to_string(top_db));
          EXPECT_EQ(spool.on_disk(), where == LogMelSpool::Storage::kScratchFile);
          EXPECT_EQ(spool.n_samples(), n);
          ASSERT_EQ(spool.n_frames(), want.size(1));
          EXPECT_TRUE(torch::equal(spool.all().to(torch::kFloat32), want));
          EXPECT_EQ(spool.all().scalar_type(), f16 ? torch::kHalf : torch::kFloat32);
          EXPECT_EQ(spool.min_value(), want.min().item<float>());
          const int64_t T = spool.n_frames();
          for (auto [f0, k] : std::vector<std::pair<int64_t, int64_t>>{{0, 1}, {0, T}, {T - 1, 1}, {T / 3, T / 2}, {99, 3}}) {
            if (f0 + k > T) continue;
            EXPECT_TRUE(torch::equal(spool.frames(f0, k), want.narrow(1, f0, k))) << f0 << "+" << k;
          }
          EXPECT_THROW(spool.frames(T - 1, 2), Error);
        }
      }
  // No writable temp folder: memory.
  struct TmpDir {
    const char* old = std::getenv("TMPDIR");
    std::string keep = old ? old : "";
    TmpDir() { setenv("TMPDIR", "/nonexistent/ha2g", 1); }
    ~TmpDir() { old ? setenv("TMPDIR", keep.c_str(), 1) : unsetenv("TMPDIR"); }
  };
  std::optional<TmpDir> bogus_tmp;
  bogus_tmp.emplace();
  auto x = speechlike(16000);
  const LogMelSpool spool(samples_from_memory(x.data(), int64_t(x.size())), MelOptions{});
  bogus_tmp.reset();
  EXPECT_FALSE(spool.on_disk());
  EXPECT_TRUE(torch::equal(spool.all(), log_mel_db(x, MelOptions{})));
}

TEST(InferPlan, PublishedChunkLayoutAndSliceStarts) {
  const ChunkGeometry g = chunk_geometry(ModelConfig{}, MelOptions{});
  EXPECT_EQ(g.n_poses, 34);
  EXPECT_EQ(g.hop, 512);
  // 10 s: 5 chunks, 154 frames; the published starts use the 128 mel bins.
  ChunkPlan q = plan_chunks(160000, g, true);
  EXPECT_EQ(q.n_chunks, 5);
  EXPECT_EQ(q.total_frames, 154);
  EXPECT_EQ(q.audio_frames, 150);
  EXPECT_EQ(q.spec_start, (std::vector<int64_t>{0, 25, 51, 76, 102}));
  ChunkPlan f = plan_chunks(160000, g, false);
  EXPECT_EQ(f.spec_start, (std::vector<int64_t>{0, 62, 125, 187, 250}));
  // Shorter than one window: one chunk; 36266 samples (< 34/15 s) one chunk, 36267 (> 34/15 s) two.
  EXPECT_EQ(plan_chunks(8000, g, false).n_chunks, 1);
  EXPECT_EQ(plan_chunks(8000, g, false).audio_frames, 8);
  EXPECT_EQ(plan_chunks(36266, g, false).n_chunks, 1);
  EXPECT_EQ(plan_chunks(36267, g, false).n_chunks, 2);
}

TEST(InferPlan, WordSlotsFollowThePublishedFrameDuration) {
  // Chunk 3 starts at 6.0 s; (6.0 + 34/15) − 6.0 rounds below 34/15, so the published frame duration is a
  // hair under 1/15 and a word at 8.2 s lands in slot 33 — with 1/15 it would be slot 32.
  const ChunkGeometry g = chunk_geometry(ModelConfig{}, MelOptions{});
  std::vector<Word> words = {{"late", 8.2, 8.25}};
  auto slots = chunk_word_slots(words, [](const std::string&) { return int64_t(7); }, 3, g);
  ASSERT_EQ(slots.size(), 34u);
  EXPECT_EQ(slots[33], 7);
  EXPECT_EQ(slots[32], 0);
  const double t0 = 6.0, t_end = t0 + 34.0 / 15.0;
  EXPECT_LT(t_end - t0, 34.0 / 15.0);
  EXPECT_EQ(frame_word_slots(words, [](const std::string&) { return int64_t(7); }, t0, t_end, 34, 1.0 / 15.0)[32], 7);
}

TEST(InferParity, LongAudioMatchesPublishedGenerator) {
  HA2G_REQUIRE_SHARED("parity/long_audio.safetensors");
  auto fx = parity::load_fixture(test::shared_dir() + "/parity/long_audio.safetensors");
  parity::Report r("long_audio");
  auto fn = parity::find_checker(fx.kind);
  ASSERT_NE(fn, nullptr);
  fn(fx, r);
  ASSERT_GE(r.lines().size(), 16u);
  for (const auto& l : r.lines()) EXPECT_TRUE(l.pass) << l.output << " max " << l.max_abs << " tol " << l.tol << " " << l.note;
}

TEST(InferGenerate, SilenceShortAudioAndDeterminism) {
  HA2GModel m = tiny_model();
  GenerateOptions o;
  o.speaker = 2;
  o.seed = 11;
  // Silence (all zeros) and 0.3 s of audio: padded to one window, no NaN, trimmed to the audio.
  auto r1 = generate_from_audio(m, std::vector<float>(16000 * 3, 0.f), o);
  EXPECT_EQ(r1.normalized.size(0), 45);
  EXPECT_TRUE(torch::isfinite(r1.normalized).all().item<bool>());
  auto r2 = generate_from_audio(m, speechlike(4800), o);
  EXPECT_EQ(r2.normalized.size(0), 5);
  EXPECT_EQ(r2.plan.n_chunks, 1);
  EXPECT_TRUE(torch::isfinite(r2.normalized).all().item<bool>());
  auto tiny = generate_from_audio(m, std::vector<float>(10, 0.1f), o);
  EXPECT_EQ(tiny.normalized.size(0), 1);
  // Same seed → same output; another seed → different ε → different output.
  auto x = speechlike(16000 * 5);
  auto a = generate_from_audio(m, x, o), b = generate_from_audio(m, x, o);
  EXPECT_TRUE(torch::equal(a.normalized, b.normalized));
  o.seed = 12;
  auto c = generate_from_audio(m, x, o);
  EXPECT_FALSE(torch::equal(a.normalized, c.normalized));
  EXPECT_EQ(a.normalized.size(0), 75);
  EXPECT_EQ(a.plan.n_chunks, 3);
  // Fixed behaviour (ε = 0): independent of the seed.
  o.quirks.eps_in_eval = false;
  auto d = generate_from_audio(m, x, o);
  o.seed = 99;
  EXPECT_TRUE(torch::equal(d.normalized, generate_from_audio(m, x, o).normalized));
}

TEST(InferGenerate, CrossFadeJoinsChunks) {
  HA2GModel m = tiny_model();
  GenerateOptions o;
  o.speaker = 1;
  o.trim_to_audio = false;
  std::vector<torch::Tensor> raw;
  auto x = speechlike(16000 * 5);
  MelOptions mo;
  mo.float16_output = true;
  auto spec = log_mel_db(x, mo);
  auto r = generate_from_spectrogram(m, spec, int64_t(x.size()), 16000, o,
                                     [&](const ChunkTrace& t) { raw.push_back(t.out->final_out()[0].clone()); });
  ASSERT_EQ(raw.size(), 3u);
  EXPECT_EQ(r.normalized.size(0), 34 + 30 * 2);
  // Chunk 1's first 4 frames are blended with chunk 0's last 4; the rest are chunk 1's own frames.
  for (int j = 0; j < 4; ++j) {
    auto expect = raw[0][30 + j] * double(4 - j) / 5 + raw[1][j] * double(j + 1) / 5;
    EXPECT_LT((r.normalized[30 + j] - expect).abs().max().item<double>(), 1e-6);
  }
  EXPECT_TRUE(torch::equal(r.normalized.slice(0, 34, 60), raw[1].slice(0, 4, 30)));
  EXPECT_TRUE(torch::equal(r.normalized.slice(0, 0, 30), raw[0].slice(0, 0, 30)));
}

// The streaming callback (GenerateOptions::on_frames): in order, no gaps or overlap, one block per chunk,
// only final frames (the cross-fade has happened), together exactly the result — trimmed or not, for
// short padded input and long input alike; a throwing callback abandons the generation.
TEST(InferGenerate, FrameCallbackDeliversFinalFramesPerChunk) {
  HA2GModel m = tiny_model();
  for (const auto& [seconds, trim] : std::vector<std::pair<double, bool>>{{6.5, true}, {4.27, false}, {0.4, true},
                                                                          {2.2, true}}) {
    GenerateOptions o;
    o.speaker = 1;
    o.seed = 4;
    o.trim_to_audio = trim;
    auto x = speechlike(int64_t(seconds * 16000));
    torch::Tensor ref;
    if (seconds == 6.5) ref = generate_from_audio(m, x, o).normalized;
    std::vector<FrameBlock> blocks;
    o.on_frames = [&](const FrameBlock& b) { blocks.push_back(b); };
    auto r = generate_from_audio(m, x, o);
    SCOPED_TRACE(std::to_string(seconds) + " s, trim " + std::to_string(trim));
    if (ref.defined()) ASSERT_TRUE(torch::equal(r.normalized, ref)) << "the callback must not change the result";
    ASSERT_EQ(int64_t(blocks.size()), r.plan.n_chunks) << "one block per chunk";
    int64_t next = 0;
    for (size_t i = 0; i < blocks.size(); ++i) {
      const FrameBlock& b = blocks[i];
      EXPECT_EQ(b.first, next);
      EXPECT_EQ(b.chunk, int64_t(i));
      EXPECT_EQ(b.n_chunks, r.plan.n_chunks);
      EXPECT_EQ(b.total_frames, r.normalized.size(0));
      EXPECT_EQ(b.speaker, r.speaker);
      ASSERT_GE(b.normalized.size(0), 1);
      // Final: equal to the result's frames (the blended ones included), not the raw chunk output.
      EXPECT_TRUE(torch::equal(b.normalized, r.normalized.narrow(0, b.first, b.normalized.size(0))));
      if (i + 1 < blocks.size()) EXPECT_EQ(b.normalized.size(0), 30);
      next += b.normalized.size(0);
    }
    EXPECT_EQ(next, r.normalized.size(0));
    const torch::Tensor before = r.normalized.clone(), first_block = blocks.front().normalized.clone();
    blocks.front().normalized.add_(1.0);  // the receiver owns its copy
    EXPECT_TRUE(torch::equal(r.normalized, before));
    blocks.front().normalized.copy_(first_block);
    // Without keeping the output (a window of one chunk): the same blocks, no result tensor.
    std::vector<FrameBlock> windowed;
    o.keep_output = false;
    o.on_frames = [&](const FrameBlock& b) { windowed.push_back(b); };
    auto w = generate_from_audio(m, x, o);
    EXPECT_FALSE(w.normalized.defined());
    EXPECT_EQ(w.n_frames, r.normalized.size(0));
    ASSERT_EQ(windowed.size(), blocks.size());
    for (size_t i = 0; i < blocks.size(); ++i) {
      EXPECT_EQ(windowed[i].first, blocks[i].first);
      EXPECT_EQ(windowed[i].total_frames, blocks[i].total_frames);
      EXPECT_TRUE(torch::equal(windowed[i].normalized, blocks[i].normalized)) << "block " << i;
    }
    o.on_frames = nullptr;
    EXPECT_THROW(generate_from_audio(m, x, o), Error);  // the frames would have nowhere to go
  }
  // Abandoning: the exception reaches the caller after the first chunk, nothing more is generated.
  GenerateOptions o;
  o.speaker = 1;
  int calls = 0;
  o.on_frames = [&](const FrameBlock&) {
    ++calls;
    throw std::runtime_error("client gone");
  };
  EXPECT_THROW(generate_from_audio(m, speechlike(16000 * 8), o), std::runtime_error);
  EXPECT_EQ(calls, 1);
}

TEST(InferGenerate, BadInputsAreClearErrors) {
  HA2GModel m = tiny_model();
  GenerateOptions o;
  o.speaker = 7;  // the model has 5 rows
  EXPECT_THROW(generate_from_audio(m, speechlike(16000), o), Error);
  o.speaker = 1;
  o.seed_poses = torch::zeros({2, 126});
  EXPECT_THROW(generate_from_audio(m, speechlike(16000), o), Error);
  o.seed_poses = torch::full({4, 126}, NAN);
  EXPECT_THROW(generate_from_audio(m, speechlike(16000), o), Error);
  o.seed_poses = torch::Tensor();
  EXPECT_THROW(generate_from_audio(m, {}, o), Error);
  // Words past the end of the audio are harmless.
  o.words = {{"hello", 0.2, 0.5}, {"far", 100.0, 101.0}};
  o.word_index = make_word_index({"<pad>", "<sos>", "<eos>", "<unk>", "hello"});
  EXPECT_EQ(o.word_index("hello"), 4);
  EXPECT_EQ(o.word_index("nope"), 3);
  auto r = generate_from_audio(m, speechlike(16000), o);
  EXPECT_EQ(r.normalized.size(0), 15);
}

TEST(InferPipeline, StreamedFileGivesTheSameGesturesAsSamplesInMemory) {
  // 44.1 kHz stereo float WAV: decoded, downmixed and resampled in blocks; 12 s (several chunks) and 1 s
  // (shorter than a chunk: read whole and padded).
  std::string dir = test::temp_dir("infer_streamed");
  HA2GModel m = tiny_model();
  ModelFileInfo info;
  info.words = {"<pad>", "<sos>", "<eos>", "<unk>", "hello", "world", "a", "b", "c", "d", "e", "f"};
  save_model_file(dir + "/m.safetensors", m, info);
  for (double seconds : {12.0, 1.0}) {
    const auto mono = speechlike(int64_t(44100 * seconds));
    std::vector<float> stereo;
    for (float v : mono) stereo.insert(stereo.end(), {v, 0.5f * v});
    const std::string wav = dir + "/speech.wav";
    write_wav(wav, stereo.data(), int64_t(mono.size()), 44100, 2, WavEncoding::kFloat32);
    media::AudioInput in;
    in.path = wav;
    PipelineOptions p;
    p.model_path = dir + "/m.safetensors";
    p.formats = {"npy", "mp4"};
    p.width = 160;
    p.height = 120;
    p.progress = false;
    p.seed = 5;
    p.keep_result = true;
    p.out_dir = dir + "/streamed";
    const std::vector<Word> words = {{"hello", 0.1, 0.6}, {"world", 0.7, 1.2}};
    PipelineReport a = run_pipeline_streamed(in, words, {{"words_file", "w.tsv"}}, p);
    p.out_dir = dir + "/memory";
    PipelineReport b = run_pipeline(media::load_audio_input(in), words, {}, p);
    ASSERT_EQ(a.result.normalized.sizes(), b.result.normalized.sizes()) << seconds;
    EXPECT_TRUE(torch::equal(a.result.normalized, b.result.normalized)) << seconds;
    EXPECT_NEAR(a.result.audio_seconds, seconds, 1e-3);
    Motion back = load_motion(dir + "/streamed/gestures.npy");
    EXPECT_EQ(back.n_frames(), b.result.normalized.size(0));
    // The video's soundtrack is the source decoded again.
    EXPECT_GT(fs::file_size(dir + "/streamed/gestures.mp4"), 1000u);
  }
  // A file that is not audio: a one-line error, nothing written.
  {
    std::ofstream(dir + "/bad.wav") << "RIFF nonsense";
    media::AudioInput in;
    in.path = dir + "/bad.wav";
    PipelineOptions p;
    p.model_path = dir + "/m.safetensors";
    p.out_dir = dir + "/bad";
    p.progress = false;
    EXPECT_THROW(run_pipeline_streamed(in, {}, {}, p), Error);
    EXPECT_FALSE(fs::exists(dir + "/bad/gestures.npy"));
  }
}

TEST(InferPipeline, WritesAllOutputsAndFailsCleanly) {
  std::string dir = test::temp_dir("infer_pipeline");
  HA2GModel m = tiny_model();
  ModelFileInfo info;
  info.hint = "tiny test model";
  info.words = {"<pad>", "<sos>", "<eos>", "<unk>", "hello", "world", "a", "b", "c", "d", "e", "f"};  // n_words 12
  info.speakers = {"", "alice", "bob", "carol", "dan"};
  save_model_file(dir + "/m.safetensors", m, info);
  PipelineOptions p;
  p.model_path = dir + "/m.safetensors";
  p.out_dir = dir + "/out";
  p.speaker = "bob";
  p.width = 160;
  p.height = 120;
  p.progress = false;
  auto x = speechlike(16000 * 3);
  auto rep = run_pipeline(x, {{"hello", 0.1, 0.6}, {"world", 0.7, 1.2}}, {{"file", "synthetic"}}, p);
  EXPECT_EQ(rep.written.size(), 4u);
  for (const char* ext : {"json", "npy", "bvh", "mp4"}) EXPECT_TRUE(fs::exists(p.out_dir + "/gestures." + ext)) << ext;
  EXPECT_EQ(rep.result.speaker, 2);
  EXPECT_EQ(rep.result.n_frames, 45);
  EXPECT_FALSE(rep.result.normalized.defined());  // not kept: the files have it
  Motion back = load_motion(p.out_dir + "/gestures.json");
  EXPECT_EQ(back.n_frames(), 45);
  EXPECT_EQ(back.info["settings"]["speaker_name"], "bob");
  EXPECT_NE(rep.summary.find("real time"), std::string::npos);
  // Continuing from the previous output as seed poses.
  p.seed_poses_path = p.out_dir + "/gestures.json";
  p.formats = {"npy"};
  p.out_dir = dir + "/out2";
  EXPECT_NO_THROW(run_pipeline(x, {}, {}, p));
  // Unknown speaker, unwritable folder, missing model: one-line errors, nothing written.
  p.speaker = "zoe";
  EXPECT_THROW(run_pipeline(x, {}, {}, p), Error);
  p.speaker = "random";
  fs::create_directories(dir + "/ro");
  fs::permissions(dir + "/ro", fs::perms::owner_read | fs::perms::owner_exec);
  p.out_dir = dir + "/ro/sub";
  if (::geteuid() != 0) EXPECT_THROW(run_pipeline(x, {}, {}, p), Error);
  fs::permissions(dir + "/ro", fs::perms::owner_all);
  p.out_dir = dir + "/out3";
  p.model_path = dir + "/missing.safetensors";
  EXPECT_THROW(run_pipeline(x, {}, {}, p), Error);
  EXPECT_FALSE(fs::exists(dir + "/out3/gestures.npy"));
  EXPECT_THROW(parse_formats("json,gif"), Error);
  EXPECT_EQ(parse_formats(" bvh, json,bvh"), (std::vector<std::string>{"bvh", "json"}));
}

TEST(InferPipeline, DefaultModelLookupHonoursEnvironment) {
  std::string dir = test::temp_dir("infer_default");
  std::string f = dir + "/x.safetensors";
  write_bytes_atomic(f, "x");
  ::setenv("HA2G_MODEL", f.c_str(), 1);
  EXPECT_EQ(default_model_path(), f);
  ::setenv("HA2G_MODEL", (dir + "/none.safetensors").c_str(), 1);
  try {
    std::string p = default_model_path();  // may exist in a source tree with a shipped model
    EXPECT_TRUE(fs::exists(p));
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--model"), std::string::npos);
  }
  ::unsetenv("HA2G_MODEL");
}
