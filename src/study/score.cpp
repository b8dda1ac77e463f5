// Un-blinding and scoring of a user study's answers (see score.h).
#include "study/score.h"

#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>

#include "common/atomic_file.h"
#include "common/error.h"
#include "study/form.h"

namespace ha2g::study {
namespace {
// Fields of one row; spaces around a field and the quotes a spreadsheet may add ("p01") are dropped.
std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> f(1);
  for (char c : line) {
    if (c == ',')
      f.emplace_back();
    else
      f.back() += c;
  }
  for (auto& x : f) {
    const size_t a = x.find_first_not_of(" \t"), b = x.find_last_not_of(" \t");
    x = a == std::string::npos ? std::string() : x.substr(a, b - a + 1);
    if (x.size() >= 2 && x.front() == '"' && x.back() == '"') x = x.substr(1, x.size() - 2);
  }
  return f;
}

std::string num(double v, int prec) {
  if (!std::isfinite(v)) return "";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}
std::string pnum(double p) {
  if (!std::isfinite(p)) return "";
  char b[64];
  std::snprintf(b, sizeof b, p < 1e-4 ? "%.2e" : "%.4f", p);
  return b;
}
// Which p-value: "exact", "normal", or "none" (no non-zero difference).
const char* test_name(const WilcoxonResult& w) { return w.n == 0 ? "none" : w.exact ? "exact" : "normal"; }
nlohmann::json jnum(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }
}  // namespace

std::vector<Answer> read_answers_csv(const std::string& path, const StudyKey& key) {
  const std::string text = read_file(path, size_t(64) << 20);
  std::istringstream in(text);
  std::string line;
  int64_t n = 0;
  std::vector<Answer> out;
  std::set<std::array<int64_t, 3>> seen;
  auto bad = [&](const std::string& what) { fail(path, "line " + std::to_string(n) + ": " + what); };
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (n == 1) {
      if (line.size() >= 3 && line.compare(0, 3, "\xEF\xBB\xBF") == 0) line.erase(0, 3);  // a spreadsheet's BOM
      std::string joined;
      for (const auto& x : split_csv_line(line)) joined += (joined.empty() ? "" : ",") + x;
      if (joined != answers_csv_header()) bad("expected the header \"" + answers_csv_header() + "\"");
      continue;
    }
    if (line.empty()) continue;
    const auto f = split_csv_line(line);
    if (f.size() != size_t(4 + kQuestions))
      bad("expected " + std::to_string(4 + kQuestions) + " fields, got " + std::to_string(f.size()));
    if (f[0] != key.study_id) bad("answers of study '" + f[0] + "', the key is of study '" + key.study_id + "'");
    Answer a;
    a.participant = key.participant_index(f[1]);
    if (a.participant < 0) bad("unknown participant '" + f[1] + "'");
    a.clip = key.clip_index(f[2]);
    if (a.clip < 0) bad("unknown clip '" + f[2] + "'");
    a.position = -1;
    for (size_t i = 0; i < key.methods.size(); ++i)
      if (f[3] == position_label(int64_t(i))) a.position = int64_t(i);
    if (a.position < 0) bad("unknown position '" + f[3] + "' (A.." + position_label(int64_t(key.methods.size()) - 1) + ")");
    for (int q = 0; q < kQuestions; ++q) {
      const std::string& v = f[size_t(4 + q)];
      if (v.empty()) continue;  // not answered
      if (v.size() != 1 || v[0] < '1' || v[0] > '5') bad(std::string(kQuestionIds[q]) + " rating '" + v + "' is not 1..5");
      a.rating[size_t(q)] = v[0] - '0';
    }
    if (!seen.insert({a.participant, a.clip, a.position}).second)
      bad("participant " + f[1] + ", clip " + f[2] + ", position " + f[3] + " given twice");
    out.push_back(a);
  }
  if (n == 0) fail(path, "empty file (expected the header \"" + answers_csv_header() + "\")");
  return out;
}

std::vector<Answer> read_answers(const std::vector<std::string>& paths, const StudyKey& key) {
  require(!paths.empty(), "study score", "no answer file given");
  std::vector<Answer> all;
  std::set<std::array<int64_t, 3>> seen;
  for (const auto& p : paths) {
    for (const Answer& a : read_answers_csv(p, key)) {
      if (!seen.insert({a.participant, a.clip, a.position}).second)
        fail(p, "participant " + key.participants[size_t(a.participant)].id + ", clip " + key.clips[size_t(a.clip)] +
                    ", position " + position_label(a.position) + " is also in an earlier file");
      all.push_back(a);
    }
  }
  return all;
}

StudyScores score_study(const StudyKey& key, const std::vector<Answer>& answers, const WilcoxonOptions& opt) {
  StudyScores s;
  s.methods = key.methods;
  const size_t M = key.methods.size(), C = key.clips.size(), P = key.participants.size();
  // rating[q][participant][clip][method] (0 = none): un-blinded through the placement.
  std::vector<int> grid(size_t(kQuestions) * P * C * M, 0);
  auto at = [&](int q, size_t p, size_t c, size_t m) -> int& { return grid[((size_t(q) * P + p) * C + c) * M + m]; };
  std::set<int64_t> who;
  for (const Answer& a : answers) {
    const int64_t m = key.participants[size_t(a.participant)].placement[size_t(a.clip)][size_t(a.position)];
    bool any = false;
    for (int q = 0; q < kQuestions; ++q) {
      at(q, size_t(a.participant), size_t(a.clip), size_t(m)) = a.rating[size_t(q)];
      any = any || a.rating[size_t(q)] > 0;
      if (a.rating[size_t(q)] == 0) ++s.missing_ratings;
    }
    if (any) {
      ++s.answered_rows;
      who.insert(a.participant);
    }
  }
  s.participants = int64_t(who.size());
  for (int q = 0; q < kQuestions; ++q) {
    for (size_t m = 0; m < M; ++m) {
      std::vector<double> v;
      for (size_t p = 0; p < P; ++p)
        for (size_t c = 0; c < C; ++c)
          if (at(q, p, c, m) > 0) v.push_back(at(q, p, c, m));
      s.ci[size_t(q)].push_back(mean_ci(v));
    }
    std::vector<double> ps;
    for (size_t a = 0; a < M; ++a)
      for (size_t b = a + 1; b < M; ++b) {
        std::vector<double> x, y;  // pairs where the participant rated both in the same clip
        for (size_t p = 0; p < P; ++p)
          for (size_t c = 0; c < C; ++c)
            if (at(q, p, c, a) > 0 && at(q, p, c, b) > 0) {
              x.push_back(at(q, p, c, a));
              y.push_back(at(q, p, c, b));
            }
        PairTest t;
        t.a = int64_t(a);
        t.b = int64_t(b);
        t.test = wilcoxon_signed_rank(x, y, opt);
        ps.push_back(t.test.p);
        s.pairs[size_t(q)].push_back(t);
      }
    const auto adj = holm_adjust(ps);
    for (size_t i = 0; i < adj.size(); ++i) s.pairs[size_t(q)][i].p_holm = adj[i];
  }
  return s;
}

std::string scores_markdown(const StudyScores& s) {
  std::ostringstream os;
  os << "Ratings 1–5, mean ± 95 % CI (Student's t over all ratings of the method); " << s.participants
     << " participants, " << s.answered_rows << " rated videos × positions, " << s.missing_ratings
     << " ratings missing; (n) = ratings.\n\n| method |";
  for (const char* q : kQuestionIds) os << " " << q << " |";
  os << "\n|---|";
  for (int q = 0; q < kQuestions; ++q) os << "---|";
  os << "\n";
  for (size_t m = 0; m < s.methods.size(); ++m) {
    os << "| " << s.methods[m] << " |";
    for (int q = 0; q < kQuestions; ++q) {
      const MeanCI& c = s.ci[size_t(q)][m];
      os << " " << num(c.mean, 2) << (std::isfinite(c.half) ? " ± " + num(c.half, 2) : "") << " (" << c.n << ") |";
    }
    os << "\n";
  }
  if (s.methods.size() > 1) {
    os << "\nWilcoxon signed-rank tests, paired per participant × clip, two-sided (zero differences dropped; exact "
          "without ties for n ≤ 50, else the normal approximation with the tie correction); Holm-adjusted over the "
          "pairs of each question.\n\n| question | method 1 | method 2 | pairs | n | W+ | W− | p | p (Holm) | test | mean 1 − 2 |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (int q = 0; q < kQuestions; ++q)
      for (const PairTest& t : s.pairs[size_t(q)])
        os << "| " << kQuestionIds[q] << " | " << s.methods[size_t(t.a)] << " | " << s.methods[size_t(t.b)] << " | "
           << t.test.n_pairs << " | " << t.test.n << " | " << num(t.test.w_plus, 1) << " | " << num(t.test.w_minus, 1)
           << " | " << pnum(t.test.p) << " | " << pnum(t.p_holm) << " | " << test_name(t.test)
           << " | " << num(t.test.mean_diff, 3) << " |\n";
  }
  return os.str();
}

std::string scores_csv(const StudyScores& s) {
  std::string o = "method,question,n,mean,sd,ci95_low,ci95_high\n";
  for (int q = 0; q < kQuestions; ++q)
    for (size_t m = 0; m < s.methods.size(); ++m) {
      const MeanCI& c = s.ci[size_t(q)][m];
      o += s.methods[m] + "," + kQuestionIds[q] + "," + std::to_string(c.n) + "," + num(c.mean, 6) + "," + num(c.sd, 6) +
           "," + num(c.low(), 6) + "," + num(c.high(), 6) + "\n";
    }
  return o;
}

std::string pairs_csv(const StudyScores& s) {
  std::string o = "question,method_a,method_b,n_pairs,n_zero,n,w_plus,w_minus,statistic,z,p,p_holm,test,mean_diff\n";
  for (int q = 0; q < kQuestions; ++q)
    for (const PairTest& t : s.pairs[size_t(q)]) {
      const WilcoxonResult& w = t.test;
      o += std::string(kQuestionIds[q]) + "," + s.methods[size_t(t.a)] + "," + s.methods[size_t(t.b)] + "," +
           std::to_string(w.n_pairs) + "," + std::to_string(w.n_zero) + "," + std::to_string(w.n) + "," +
           num(w.w_plus, 1) + "," + num(w.w_minus, 1) + "," + num(w.statistic, 1) + "," + num(w.z, 6) + "," +
           num(w.p, 8) + "," + num(t.p_holm, 8) + "," + test_name(w) + "," + num(w.mean_diff, 6) + "\n";
    }
  return o;
}

nlohmann::json scores_json(const StudyScores& s) {
  nlohmann::json j = {{"format", "ha2g-study-scores"},
                      {"participants", s.participants},
                      {"answered_rows", s.answered_rows},
                      {"missing_ratings", s.missing_ratings},
                      {"methods", nlohmann::json::array()},
                      {"wilcoxon", nlohmann::json::array()}};
  for (size_t m = 0; m < s.methods.size(); ++m) {
    nlohmann::json mj = {{"method", s.methods[m]}};
    for (int q = 0; q < kQuestions; ++q) {
      const MeanCI& c = s.ci[size_t(q)][m];
      mj[kQuestionIds[q]] = {{"n", c.n}, {"mean", jnum(c.mean)}, {"sd", jnum(c.sd)}, {"ci95", {jnum(c.low()), jnum(c.high())}}};
    }
    j["methods"].push_back(mj);
  }
  for (int q = 0; q < kQuestions; ++q)
    for (const PairTest& t : s.pairs[size_t(q)]) {
      const WilcoxonResult& w = t.test;
      j["wilcoxon"].push_back({{"question", kQuestionIds[q]}, {"a", s.methods[size_t(t.a)]}, {"b", s.methods[size_t(t.b)]},
                               {"n_pairs", w.n_pairs}, {"n_zero", w.n_zero}, {"n", w.n}, {"w_plus", jnum(w.w_plus)},
                               {"w_minus", jnum(w.w_minus)}, {"statistic", jnum(w.statistic)}, {"z", jnum(w.z)},
                               {"p", jnum(w.p)}, {"p_holm", jnum(t.p_holm)}, {"exact", w.exact}, {"ties", w.ties},
                               {"mean_diff", jnum(w.mean_diff)}});
    }
  return j;
}

}  // namespace ha2g::study
