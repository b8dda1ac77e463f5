// Tests of the user-study kit: the seeded blinding and its key, the statistics (against scipy's numbers),
// the answer CSV's validation, the form, and `ha2g study make` → synthesized answers → `ha2g study score`.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "audio/wav.h"
#include "baselines/baseline_model.h"
#include "common/error.h"
#include "data/store.h"
#include "modelfile/model_file.h"
#include "study/design.h"
#include "study/form.h"
#include "study/score.h"
#include "study/stats.h"
#include "testing.h"
#include "tiny_eval_data.h"

namespace {
using namespace ha2g;
using namespace ha2g::study;
namespace fs = std::filesystem;

std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
std::string exe() { return test::binary_dir() + "/ha2g"; }

bool is_permutation_of(const std::vector<int64_t>& v, int64_t n) {
  std::vector<int64_t> s = v;
  std::sort(s.begin(), s.end());
  if (int64_t(s.size()) != n) return false;
  for (int64_t i = 0; i < n; ++i)
    if (s[size_t(i)] != i) return false;
  return true;
}

std::vector<nlohmann::json> sources(int n) {
  std::vector<nlohmann::json> s;
  for (int i = 0; i < n; ++i) s.push_back({{"index", i}});
  return s;
}

// ---------------------------------------------------------------- blinding

TEST(StudyDesign, PermutationsAreUniformAndDeterministic) {
  EXPECT_EQ(seeded_permutation(7, 3), seeded_permutation(7, 3));
  EXPECT_NE(seeded_permutation(7, 3), seeded_permutation(7, 4));
  EXPECT_TRUE(seeded_permutation(0, 1).empty());
  // Each of the 6 orders of 3 items about equally often over 6000 seeds (expected 1000 each; σ ≈ 29).
  std::map<std::vector<int64_t>, int> count;
  for (uint64_t s = 0; s < 6000; ++s) {
    auto p = seeded_permutation(3, s);
    ASSERT_TRUE(is_permutation_of(p, 3));
    ++count[p];
  }
  EXPECT_EQ(count.size(), 6u);
  for (const auto& [p, c] : count) EXPECT_NEAR(c, 1000, 150);
  auto c = choose_items(50, 10, 9);
  EXPECT_EQ(c.size(), 10u);
  EXPECT_TRUE(std::is_sorted(c.begin(), c.end()));
  EXPECT_EQ(std::set<int64_t>(c.begin(), c.end()).size(), 10u);
  EXPECT_GE(c.front(), 0);
  EXPECT_LT(c.back(), 50);
  EXPECT_EQ(c, choose_items(50, 10, 9));
  EXPECT_NE(c, choose_items(50, 10, 10));
  EXPECT_THROW(choose_items(5, 6, 0), Error);
  EXPECT_THROW(choose_items(5, 0, 0), Error);
}

TEST(StudyDesign, EveryPlacementIsAPermutationAndTheKeyRoundTrips) {
  const std::vector<std::string> methods{"HA2G", "Trimodal", "Ground truth"};
  const StudyKey k = make_design(methods, {"a.safetensors", "b.safetensors", ""}, sources(5), 4, 11);
  ASSERT_EQ(k.participants.size(), 4u);
  ASSERT_EQ(k.clips.size(), 5u);
  EXPECT_EQ(k.clips[0], "c01");
  EXPECT_EQ(k.participants[3].id, "p04");
  std::set<std::vector<int64_t>> placements;
  for (const auto& p : k.participants) {
    EXPECT_TRUE(is_permutation_of(p.clip_order, 5)) << p.id;
    ASSERT_EQ(p.placement.size(), 5u);
    for (const auto& row : p.placement) {
      EXPECT_TRUE(is_permutation_of(row, 3)) << p.id;
      placements.insert(row);
    }
  }
  EXPECT_GT(placements.size(), 2u);  // 20 shuffles of 3 methods: not all the same order
  // Deterministic per seed, different for another seed.
  const StudyKey again = make_design(methods, {"a.safetensors", "b.safetensors", ""}, sources(5), 4, 11);
  EXPECT_EQ(key_to_json(again).dump(), key_to_json(k).dump());
  const StudyKey other = make_design(methods, {"a.safetensors", "b.safetensors", ""}, sources(5), 4, 12);
  EXPECT_NE(other.study_id, k.study_id);
  // The key file says the same as the design: position → method name per participant and clip.
  const nlohmann::json j = key_to_json(k);
  for (size_t p = 0; p < 4; ++p)
    for (size_t c = 0; c < 5; ++c)
      for (size_t i = 0; i < 3; ++i)
        EXPECT_EQ(j["participants"][p]["placement"][k.clips[c]][position_label(int64_t(i))],
                  methods[size_t(k.participants[p].placement[c][i])]);
  const StudyKey back = key_from_json(nlohmann::json::parse(j.dump()), "key.json");
  EXPECT_EQ(key_to_json(back).dump(), j.dump());
  // A tampered key: one method at two positions.
  nlohmann::json bad = j;
  bad["participants"][1]["placement"]["c02"]["A"] = bad["participants"][1]["placement"]["c02"]["B"];
  EXPECT_THROW(key_from_json(bad, "key.json"), Error);
  bad = j;
  bad["participants"][0]["clip_order"][0] = "c09";
  EXPECT_THROW(key_from_json(bad, "key.json"), Error);
  EXPECT_THROW(make_design({}, {}, sources(2), 1, 0), Error);
  EXPECT_THROW(make_design(methods, {"", "", ""}, sources(2), 0, 0), Error);
}

// ---------------------------------------------------------------- statistics
// Reference numbers from scipy 1.10.1 (/usr/bin/python3: scipy.stats.t.ppf, scipy.stats.wilcoxon), computed
// once offline with the calls given in each comment.

TEST(StudyStats, StudentTQuantileAndMeanCI) {
  // scipy.stats.t.ppf(0.975, df) for df = 1, 2, 4, 11, 100.
  EXPECT_NEAR(student_t_quantile(0.975, 1), 12.706204736432095, 1e-9);
  EXPECT_NEAR(student_t_quantile(0.975, 2), 4.302652729911275, 1e-9);
  EXPECT_NEAR(student_t_quantile(0.975, 4), 2.7764451051977987, 1e-9);
  EXPECT_NEAR(student_t_quantile(0.975, 11), 2.200985160082949, 1e-9);
  EXPECT_NEAR(student_t_quantile(0.975, 100), 1.9839715184496334, 1e-9);
  EXPECT_NEAR(student_t_quantile(0.025, 4), -2.7764451051977987, 1e-9);
  EXPECT_NEAR(student_t_cdf(student_t_quantile(0.9, 7), 7), 0.9, 1e-12);
  // x = [4,5,3,4,2,5,4]: mean, t.ppf(0.975, 6)·std(ddof=1)/√7.
  const MeanCI c = mean_ci({4, 5, 3, 4, 2, 5, 4});
  EXPECT_EQ(c.n, 7);
  EXPECT_NEAR(c.mean, 3.857142857142857, 1e-12);
  EXPECT_NEAR(c.half, 0.9887016921407482, 1e-9);
  EXPECT_NEAR(c.low(), 2.868441165002109, 1e-9);
  EXPECT_NEAR(c.high(), 4.845844549283606, 1e-9);
  EXPECT_TRUE(std::isnan(mean_ci({3}).half));
  EXPECT_TRUE(std::isnan(mean_ci({}).mean));
}

TEST(StudyStats, WilcoxonMatchesScipy) {
  // d = [1.5,-0.3,2.1,0.7,3.2,-1.1,0.4,2.6,-0.9,1.8]: wilcoxon(d, mode='exact') → T 10, p 0.083984375;
  // mode='approx' → p 0.07446183141740546.
  const std::vector<double> d{1.5, -0.3, 2.1, 0.7, 3.2, -1.1, 0.4, 2.6, -0.9, 1.8};
  const std::vector<double> zero(d.size(), 0.0);
  WilcoxonResult r = wilcoxon_signed_rank(d, zero);
  EXPECT_TRUE(r.exact);
  EXPECT_FALSE(r.ties);
  EXPECT_EQ(r.statistic, 10);
  EXPECT_EQ(r.w_minus, 10);
  EXPECT_EQ(r.w_plus, 45);
  EXPECT_NEAR(r.p, 0.083984375, 1e-15);
  WilcoxonOptions normal;
  normal.exact_max_n = 0;
  r = wilcoxon_signed_rank(d, zero, normal);
  EXPECT_FALSE(r.exact);
  EXPECT_NEAR(r.p, 0.07446183141740546, 1e-12);
  // wilcoxon([1..6], mode='exact') → 0.03125 (all positive: 2 / 2^6).
  EXPECT_NEAR(wilcoxon_signed_rank({1, 2, 3, 4, 5, 6}, std::vector<double>(6, 0.0)).p, 0.03125, 1e-15);
  // Ratings with ties and zeros: wilcoxon(x, y, mode='approx', zero_method='wilcox', correction=False) →
  // T 3.5, p 0.006992801158498018 (4 zero differences dropped, 11 ranked, tie-corrected variance).
  const std::vector<double> x{5, 4, 4, 3, 5, 2, 4, 5, 3, 4, 4, 5, 3, 2, 5}, y{3, 4, 2, 3, 4, 2, 3, 3, 4, 2, 3, 4, 1, 2, 4};
  r = wilcoxon_signed_rank(x, y);
  EXPECT_FALSE(r.exact);  // tied |d|: the normal approximation
  EXPECT_TRUE(r.ties);
  EXPECT_EQ(r.n_pairs, 15);
  EXPECT_EQ(r.n_zero, 4);
  EXPECT_EQ(r.n, 11);
  EXPECT_DOUBLE_EQ(r.statistic, 3.5);
  EXPECT_NEAR(r.p, 0.006992801158498018, 1e-12);
  EXPECT_GT(r.mean_diff, 0);
  // Swapping the samples keeps p and flips the direction.
  const WilcoxonResult s = wilcoxon_signed_rank(y, x);
  EXPECT_NEAR(s.p, r.p, 1e-15);
  EXPECT_DOUBLE_EQ(s.w_plus, r.w_minus);
  // All differences zero: no test (NaN, never a made-up p).
  EXPECT_TRUE(std::isnan(wilcoxon_signed_rank({3, 4}, {3, 4}).p));
  EXPECT_THROW(wilcoxon_signed_rank({1, 2}, {1}), Error);
}

TEST(StudyStats, HolmAdjustment) {
  // By hand: sorted 0.01·3 = 0.03, 0.03·2 = 0.06, 0.04·1 = 0.04 → raised to 0.06 (monotone); NaN kept.
  const auto a = holm_adjust({0.01, 0.04, 0.03, NAN});
  EXPECT_NEAR(a[0], 0.03, 1e-15);
  EXPECT_NEAR(a[1], 0.06, 1e-15);
  EXPECT_NEAR(a[2], 0.06, 1e-15);
  EXPECT_TRUE(std::isnan(a[3]));
  EXPECT_EQ(holm_adjust({0.6, 0.7})[0], 1.0);  // capped at 1
}

// ---------------------------------------------------------------- answers and form

TEST(StudyAnswers, BadRowsAreOneLineErrors) {
  const StudyKey k = make_design({"X", "Y"}, {"", ""}, sources(2), 2, 1);
  const std::string d = test::temp_dir("study_answers");
  auto write = [&](const std::string& name, const std::string& body) {
    std::ofstream(d + "/" + name) << body;
    return d + "/" + name;
  };
  const std::string h = answers_csv_header() + "\n", id = k.study_id;
  // CRLF, quoted and padded fields (as a spreadsheet may save them) are read as they were meant.
  const std::string good = write("good.csv", h + id + ",p01,c01,A,5,4,3\r\n" + id + ", \"p01\",c01,B,1,,2\n");
  const auto rows = read_answers_csv(good, k);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].rating[1], 0);  // empty = not answered
  EXPECT_EQ(rows[0].rating[0], 5);
  auto expect_error = [&](const std::string& body, const std::string& what) {
    const std::string f = write("bad.csv", body);
    try {
      read_answers_csv(f, k);
      ADD_FAILURE() << "accepted: " << body;
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()).rfind(f + ": ", 0), 0u) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
    }
  };
  expect_error(h + id + ",p01,c01,A,6,4,3\n", "line 2: naturalness rating '6' is not 1..5");
  expect_error(h + id + ",p01,c01,A,0,4,3\n", "not 1..5");
  expect_error(h + id + ",p01,c01,A,4.5,4,3\n", "not 1..5");
  expect_error(h + id + ",p09,c01,A,4,4,3\n", "unknown participant 'p09'");
  expect_error(h + id + ",p01,c07,A,4,4,3\n", "unknown clip 'c07'");
  expect_error(h + id + ",p01,c01,C,4,4,3\n", "unknown position 'C'");
  expect_error(h + id + ",p01,c01,A,4,4\n", "expected 7 fields");
  expect_error(h + "0000000000000000,p01,c01,A,4,4,3\n", "answers of study");
  expect_error(h + id + ",p01,c01,A,4,4,3\n" + id + ",p01,c01,A,4,4,3\n", "line 3: participant p01, clip c01, position A given twice");
  expect_error("participant,clip\n", "line 1: expected the header");
  expect_error("", "empty file");
  EXPECT_THROW(read_answers({good, good}, k), Error);  // the same rows in two files
  EXPECT_THROW(read_answers_csv(d + "/missing.csv", k), Error);
}

TEST(StudyForm, SelfContainedAndBlinded) {
  const StudyKey k = make_design({"MethodAlpha", "MethodBeta", "Ground truth"}, {"alpha.bin", "beta.bin", ""},
                                 sources(3), 2, 5);
  const std::string html = participant_form_html(k, 1);
  for (const char* leak : {"MethodAlpha", "MethodBeta", "Ground truth", "alpha.bin"})
    EXPECT_EQ(html.find(leak), std::string::npos) << leak;
  for (const char* ext : {"http:", "https:", "<link", "src=\"/", "@import", "//cdn"})
    EXPECT_EQ(html.find(ext), std::string::npos) << ext;  // nothing from elsewhere
  for (const auto& c : k.clips) EXPECT_NE(html.find("src=\"" + c + ".mp4\""), std::string::npos) << c;
  // The clips in the participant's order, each with 3 positions × 3 questions × 5 radio buttons.
  size_t last = 0;
  for (int64_t c : k.participants[1].clip_order) {
    const size_t at = html.find("id=\"clip-" + k.clips[size_t(c)] + "\"");
    ASSERT_NE(at, std::string::npos);
    EXPECT_GT(at, last);
    last = at;
  }
  size_t radios = 0;
  for (size_t at = html.find("type=\"radio\""); at != std::string::npos; at = html.find("type=\"radio\"", at + 1)) ++radios;
  EXPECT_EQ(radios, 3u * 3u * 3u * 5u);
  for (const char* q : {"Naturalness", "Smoothness", "Synchrony", "strange angles", "rigid or stuck", "rhythmically and semantically"})
    EXPECT_NE(html.find(q), std::string::npos) << q;  // the seed's questions and instructions
  EXPECT_NE(html.find(answers_csv_header()), std::string::npos);
  EXPECT_NE(html.find("\"p02\""), std::string::npos);
}

// ---------------------------------------------------------------- the commands end to end

TEST(StudyCommands, MakeThenScoreRecoversTheRanking) {
  const std::string d = test::temp_dir("study_e2e");
  const std::string ds_dir = test::tiny_dataset(d + "/ds", 6);
  auto ds = data::Dataset::open(ds_dir);
  torch::manual_seed(2);
  ModelConfig cfg = test::tiny_config(*ds, 1);
  cfg.eval_batch_size = 2;  // 3 clips: generated in two batches
  HA2GModel h(cfg);
  save_model_file(d + "/h.safetensors", h, {});
  ModelConfig sc = cfg;
  sc.model = ModelKind::kSpeech2Gesture;
  sc.s2g_width1 = 4;
  sc.s2g_width2 = 6;
  sc.s2g_width3 = 8;
  BaselineModel s(sc);
  save_baseline_file(d + "/s.safetensors", s, {});
  ds.reset();

  std::string out;
  const std::string make = exe() + " study make --models alphanet=" + d + "/h.safetensors,betanet=" + d +
                           "/s.safetensors --data " + ds_dir + " --split val --clips 3 --participants 3 --seed 4 --out " +
                           d + "/study/ --width 48 --height 48 -q --threads 1";  // a trailing '/' names the folder
  ASSERT_EQ(test::run(make, &out), 0) << out;
  const StudyKey k = read_key(d + "/study/key/key.json");
  ASSERT_EQ(k.methods, (std::vector<std::string>{"alphanet", "betanet", "Ground truth"}));
  ASSERT_EQ(k.participants.size(), 3u);
  for (const auto& p : k.participants) {
    const std::string page = slurp(d + "/study/" + p.id + "/index.html");
    for (const char* leak : {"alphanet", "betanet", "Ground truth", "safetensors"}) EXPECT_EQ(page.find(leak), std::string::npos) << leak;
    for (const auto& c : k.clips) EXPECT_GT(fs::file_size(d + "/study/" + p.id + "/" + c + ".mp4"), 1000u) << p.id << c;
  }
  EXPECT_TRUE(fs::exists(d + "/study/index.html"));
  EXPECT_TRUE(fs::is_directory(d + "/study/answers"));
  EXPECT_EQ(k.clip_sources[0]["split"], "val");
  // A second make into the same folder is refused (it holds a study).
  EXPECT_NE(test::run(make, &out), 0);
  EXPECT_EQ(out.rfind("error: ", 0), 0u) << out;

  // Answers: the ground truth rated 5/4, "alphanet" 3/4, "betanet" 1/2 (varying by clip); one rating left empty.
  const std::map<std::string, std::array<int, 2>> level{{"Ground truth", {5, 4}}, {"alphanet", {3, 4}}, {"betanet", {1, 2}}};
  for (size_t p = 0; p < k.participants.size(); ++p) {
    std::string csv = answers_csv_header() + "\n";
    for (size_t c = 0; c < k.clips.size(); ++c)
      for (size_t i = 0; i < k.methods.size(); ++i) {
        const auto& lv = level.at(k.methods[size_t(k.participants[p].placement[c][i])]);
        csv += k.study_id + "," + k.participants[p].id + "," + k.clips[c] + "," + position_label(int64_t(i));
        for (int q = 0; q < kQuestions; ++q)
          csv += "," + ((p == 2 && c == 0 && i == 0 && q == 2) ? std::string() : std::to_string(lv[(c + size_t(q)) % 2]));
        csv += "\n";
      }
    std::ofstream(d + "/study/answers/" + k.participants[p].id + ".csv") << csv;
  }
  ASSERT_EQ(test::run(exe() + " study score " + d + "/study/answers/*.csv --key " + d + "/study/key/key.json --out " + d +
                          "/scores",
                      &out),
            0)
      << out;
  EXPECT_NE(out.find("| Ground truth |"), std::string::npos) << out;
  const auto j = nlohmann::json::parse(slurp(d + "/scores/scores.json"));
  EXPECT_EQ(j["participants"], 3);
  EXPECT_EQ(j["missing_ratings"], 1);
  std::map<std::string, nlohmann::json> by;
  for (const auto& m : j["methods"]) by[m["method"]] = m;
  for (const char* q : kQuestionIds) {
    SCOPED_TRACE(q);
    EXPECT_GT(by["Ground truth"][q]["mean"].get<double>(), by["alphanet"][q]["mean"].get<double>());
    EXPECT_GT(by["alphanet"][q]["mean"].get<double>(), by["betanet"][q]["mean"].get<double>());
    EXPECT_EQ(by["betanet"][q]["n"].get<int>() + by["alphanet"][q]["n"].get<int>() + by["Ground truth"][q]["n"].get<int>(),
              std::string(q) == "synchrony" ? 26 : 27);
  }
  int tested = 0;
  for (const auto& w : j["wilcoxon"]) {
    if (w["a"] == "alphanet" && w["b"] == "betanet") {
      ++tested;
      EXPECT_EQ(w["w_minus"].get<double>(), 0.0);  // "alphanet" above "betanet" in every pair
      EXPECT_LT(w["p"].get<double>(), 0.01);
      EXPECT_FALSE(w["exact"].get<bool>());      // tied ranks: the normal approximation
    }
  }
  EXPECT_EQ(tested, 3);
  for (const char* f : {"scores.md", "scores.csv", "wilcoxon.csv"}) EXPECT_TRUE(fs::exists(d + "/scores/" + f)) << f;

  // A bad answer file: one error line naming it.
  std::ofstream(d + "/bad.csv") << answers_csv_header() << "\n" << k.study_id << ",p01,c01,A,7,1,1\n";
  EXPECT_NE(test::run(exe() + " study score " + d + "/bad.csv --key " + d + "/study/key/key.json --out " + d + "/s2", &out), 0);
  EXPECT_EQ(out.rfind("error: " + d + "/bad.csv: line 2: ", 0), 0u) << out;

  // --audio: each model's long-audio generation of each file (HA2G and a baseline).
  write_wav(d + "/a.wav", test::click_track({0.5, 1.0, 1.5}, 2.5), 16000);
  write_wav(d + "/b.wav", test::click_track({0.3, 1.2}, 2.0), 16000);
  ASSERT_EQ(test::run(exe() + " study make --models " + d + "/h.safetensors," + d + "/s.safetensors --audio " + d +
                          "/a.wav," + d + "/b.wav --out " + d + "/astudy --key-out " + d +
                          "/akey.json --width 48 --height 48 -q --threads 1",
                      &out),
            0)
      << out;
  const StudyKey ak = read_key(d + "/akey.json");
  EXPECT_EQ(ak.methods, (std::vector<std::string>{"HA2G", "Speech2Gesture"}));
  EXPECT_EQ(ak.clips.size(), 2u);
  EXPECT_FALSE(fs::exists(d + "/astudy/key"));
  EXPECT_GT(fs::file_size(d + "/astudy/p01/c01.mp4"), 1000u);
  // An existing key is not replaced without --overwrite.
  EXPECT_NE(test::run(exe() + " study make --models " + d + "/h.safetensors --audio " + d + "/a.wav --out " + d +
                          "/other --key-out " + d + "/akey.json -q",
                      &out),
            0);
  EXPECT_NE(out.find("the key of an earlier study"), std::string::npos) << out;
  fs::remove_all(d);
}

}  // namespace
