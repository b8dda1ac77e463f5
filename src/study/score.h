// Scoring a user study (ha2g study score): reads the participants' answer CSVs (form.h), un-blinds them
// with the key, and gives mean ± 95 % CI per method and question and pairwise Wilcoxon signed-rank tests
// (paired per participant × clip) with Holm-adjusted p-values; as markdown, CSV and JSON.
#pragma once
#include <nlohmann/json.hpp>

#include <array>
#include <string>
#include <vector>

#include "study/design.h"
#include "study/stats.h"

namespace ha2g::study {

// One answer row: the ratings of one position of one clip by one participant (0 = not answered).
struct Answer {
  int64_t participant = 0, clip = 0, position = 0;  // indices into the key
  std::array<int, kQuestions> rating{0, 0, 0};
};

// Reads one answer CSV (header answers_csv_header()); Error "<path>: line N: <what>" on a malformed row,
// another study's id, an unknown participant / clip / position, a rating that is not an integer 1–5 (an
// empty field is "not answered"), or a row given twice.
std::vector<Answer> read_answers_csv(const std::string& path, const StudyKey& key);
// The same over several files; a (participant, clip, position) in two files is an Error naming the second.
std::vector<Answer> read_answers(const std::vector<std::string>& paths, const StudyKey& key);

struct PairTest {
  int64_t a = 0, b = 0;  // method indices (a < b); differences are a − b
  WilcoxonResult test;
  double p_holm = 0;     // Holm over the method pairs of the same question
};
struct StudyScores {
  std::vector<std::string> methods;
  int64_t participants = 0, answered_rows = 0, missing_ratings = 0;
  std::array<std::vector<MeanCI>, kQuestions> ci;        // [question][method]
  std::array<std::vector<PairTest>, kQuestions> pairs;   // [question] all method pairs
};
StudyScores score_study(const StudyKey& key, const std::vector<Answer>& answers, const WilcoxonOptions& opt = {});

std::string scores_markdown(const StudyScores& s);
// "method,question,n,mean,sd,ci95_low,ci95_high" and
// "question,method_a,method_b,n_pairs,n_zero,n,w_plus,w_minus,statistic,z,p,p_holm,test,mean_diff".
std::string scores_csv(const StudyScores& s);
std::string pairs_csv(const StudyScores& s);
nlohmann::json scores_json(const StudyScores& s);

}  // namespace ha2g::study
