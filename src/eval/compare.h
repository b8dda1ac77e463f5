// The paper's comparison from several evaluations on the same windows (ha2g compare): the results table
// (FGD, BC both variants, Diversity both pairings, L1) as markdown / CSV / JSON, and the seed's Fig. 1
// (BC against the threshold 0.01–0.30, one curve per method and the ground truth's) as CSV and a plot.
#pragma once
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "common/plot.h"
#include "eval/evaluator.h"

namespace ha2g::eval {

struct CompareRow {
  std::string method;  // table label
  std::string source;  // model file ("" for the ground truth)
  EvalReport report;   // evaluated with bc_sweep
};

// Values that are undefined (no window with a motion beat: BC) are left empty.
std::string compare_markdown(const std::vector<CompareRow>& rows);
// "method,fgd,bc,bc_with_mean,bc_without_mean,diversity,diversity_random,diversity_random_std,
// diversity_batch,l1,windows" (atomic write).
void write_compare_csv(const std::string& path, const std::vector<CompareRow>& rows);
nlohmann::json compare_json(const std::vector<CompareRow>& rows);
// Fig. 1: each row's headline BC variant against the threshold ("threshold,<method>,..." CSV; the plot).
// Error when a row has no sweep or the rows' thresholds differ.
void write_bc_curves_csv(const std::string& path, const std::vector<CompareRow>& rows);
LinePlot bc_curves_plot(const std::vector<CompareRow>& rows, const std::string& title);

}  // namespace ha2g::eval
