// ha2g compare's outputs: the results table and the BC-threshold curves (see compare.h).
#include "eval/compare.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "common/atomic_file.h"
#include "common/error.h"

namespace ha2g::eval {

namespace {
// Empty for an undefined value (never a made-up 0); no "-0.000".
std::string num(double v, int prec) {
  if (!std::isfinite(v)) return "";
  if (std::abs(v) < 0.5 * std::pow(10.0, -prec)) v = 0.0;
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

// BC, NaN when no window had a motion beat (BeatAccumulator::value() says 0 then).
double bc_value(const BeatAccumulator& a) { return a.defined() ? a.value() : NAN; }
double bc_of(const SweepPoint& p, bool with_mean) { return bc_value(with_mean ? p.with_mean : p.without_mean); }
double headline_bc(const EvalReport& e) { return bc_value(e.bc_headline_with_mean ? e.bc_with_mean : e.bc_without_mean); }

void check_sweeps(const std::vector<CompareRow>& rows) {
  require(!rows.empty(), "compare", "no methods");
  for (const auto& r : rows) {
    require(!r.report.sweep.empty(), "compare", r.method + " was evaluated without the BC sweep");
    require(r.report.sweep.size() == rows[0].report.sweep.size(), "compare", r.method + ": other BC thresholds");
    for (size_t i = 0; i < r.report.sweep.size(); ++i)
      require(std::abs(r.report.sweep[i].threshold - rows[0].report.sweep[i].threshold) < 1e-12, "compare",
              r.method + ": other BC thresholds");
  }
}
}  // namespace

std::string compare_markdown(const std::vector<CompareRow>& rows) {
  std::ostringstream os;
  os << "| method | FGD ↓ | BC ↑ | BC (with mean) | BC (without mean) | Diversity ↑ | Diversity (500 × 10) | L1 ↓ | windows |\n"
     << "|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : rows) {
    const auto& e = r.report;
    os << "| " << r.method << " | " << num(e.fgd.value, 3) << " | " << num(headline_bc(e), 3) << " | "
       << num(bc_value(e.bc_with_mean), 3) << " | " << num(bc_value(e.bc_without_mean), 3) << " | "
       << num(e.diversity(), 3) << " | " << num(e.diversity_random.mean, 3) << " ± " << num(e.diversity_random.std, 3)
       << " | " << num(e.l1, 4) << " | " << e.windows << " |\n";
  }
  return os.str();
}

void write_compare_csv(const std::string& path, const std::vector<CompareRow>& rows) {
  std::string s =
      "method,fgd,bc,bc_with_mean,bc_without_mean,diversity,diversity_random,diversity_random_std,diversity_batch,l1,"
      "windows\n";
  for (const auto& r : rows) {
    const auto& e = r.report;
    s += r.method + "," + num(e.fgd.value, 6) + "," + num(headline_bc(e), 6) + "," + num(bc_value(e.bc_with_mean), 6) +
         "," + num(bc_value(e.bc_without_mean), 6) + "," + num(e.diversity(), 6) + "," + num(e.diversity_random.mean, 6) +
         "," + num(e.diversity_random.std, 6) + "," + num(e.diversity_batch, 6) + "," + num(e.l1, 6) + "," +
         std::to_string(e.windows) + "\n";
  }
  write_bytes_atomic(path, s);
}

nlohmann::json compare_json(const std::vector<CompareRow>& rows) {
  nlohmann::json j = {{"format", "ha2g-compare"}, {"methods", nlohmann::json::array()}};
  for (const auto& r : rows) j["methods"].push_back({{"method", r.method}, {"model", r.source}, {"evaluation", r.report.to_json()}});
  return j;
}

void write_bc_curves_csv(const std::string& path, const std::vector<CompareRow>& rows) {
  check_sweeps(rows);
  std::string s = "threshold";
  for (const auto& r : rows) s += "," + r.method;
  s += "\n";
  for (size_t i = 0; i < rows[0].report.sweep.size(); ++i) {
    s += num(rows[0].report.sweep[i].threshold, 2);
    for (const auto& r : rows) s += "," + num(bc_of(r.report.sweep[i], r.report.bc_headline_with_mean), 6);
    s += "\n";
  }
  write_bytes_atomic(path, s);
}

LinePlot bc_curves_plot(const std::vector<CompareRow>& rows, const std::string& title) {
  check_sweeps(rows);
  LinePlot p;
  p.title = title;
  p.x_label = "motion-beat threshold";
  p.y_label = "Beat Consistency (BC)";
  for (const auto& r : rows) {
    PlotSeries s;
    s.name = r.method;
    s.dashed = r.source.empty();  // the ground truth
    for (const auto& pt : r.report.sweep) {
      s.x.push_back(pt.threshold);
      s.y.push_back(bc_of(pt, r.report.bc_headline_with_mean));
    }
    p.series.push_back(std::move(s));
  }
  return p;
}

}  // namespace ha2g::eval
