// Banded Levenshtein alignment of word sequences with a backtrace (see wer.h).
#include "asr/wer.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ha2g::asr {

WordErrors word_errors(const std::vector<std::string>& ref, const std::vector<std::string>& hyp) {
  const int64_t n = int64_t(ref.size()), m = int64_t(hyp.size());
  WordErrors e;
  e.ref = n;
  e.hyp = m;
  // Band half-width around the diagonal j ≈ i·m/n: the whole matrix when it fits in ~50 MB of moves.
  const int64_t full = std::max(n, m) + 1;
  const int64_t band = std::min(full, std::max<int64_t>(500, int64_t(25'000'000) / (n + 1)));
  const int64_t width = 2 * band + 1;
  auto centre = [&](int64_t i) { return n > 0 ? int64_t(std::llround(double(i) * double(m) / double(n))) : 0; };
  auto lo = [&](int64_t i) { return std::max<int64_t>(0, centre(i) - band); };
  auto hi = [&](int64_t i) { return std::min<int64_t>(m, centre(i) + band); };

  // Moves: 0 diagonal (match or substitution), 1 up (deletion: ref word missing), 2 left (insertion).
  std::vector<uint8_t> move(size_t((n + 1) * width), 0);
  constexpr int64_t kInf = std::numeric_limits<int64_t>::max() / 4;
  // Rows hold (cost, matches); reads outside the previous row's band are unreachable cells.
  struct Cell {
    int64_t cost = kInf, matches = 0;
  };
  std::vector<Cell> prev(size_t(m + 1)), cur(size_t(m + 1));
  auto better = [](const Cell& a, const Cell& b) {
    return a.cost < b.cost || (a.cost == b.cost && a.matches > b.matches);
  };
  for (int64_t j = 0; j <= hi(0); ++j) {
    prev[size_t(j)] = {j, 0};
    move[size_t(j - lo(0))] = 2;
  }
  for (int64_t i = 1; i <= n; ++i) {
    const int64_t a = lo(i), b = hi(i), pa = lo(i - 1), pb = hi(i - 1);
    auto at_prev = [&](int64_t j) { return j >= pa && j <= pb ? prev[size_t(j)] : Cell{}; };
    for (int64_t j = a; j <= b; ++j) {
      Cell best{}, c;
      uint8_t mv = 1;
      if (j > 0) {
        c = at_prev(j - 1);
        if (c.cost < kInf) {
          const bool eq = ref[size_t(i - 1)] == hyp[size_t(j - 1)];
          best = {c.cost + (eq ? 0 : 1), c.matches + (eq ? 1 : 0)};
          mv = 0;
        }
      }
      c = at_prev(j);
      if (c.cost < kInf && better({c.cost + 1, c.matches}, best)) {
        best = {c.cost + 1, c.matches};
        mv = 1;
      }
      if (j > a && cur[size_t(j - 1)].cost < kInf && better({cur[size_t(j - 1)].cost + 1, cur[size_t(j - 1)].matches}, best)) {
        best = {cur[size_t(j - 1)].cost + 1, cur[size_t(j - 1)].matches};
        mv = 2;
      }
      cur[size_t(j)] = best;
      move[size_t(i * width + (j - a))] = mv;
    }
    std::swap(prev, cur);
  }
  // Backtrace from (n, m); the band always contains both corners.
  int64_t i = n, j = m;
  while (i > 0 || j > 0) {
    const uint8_t mv = i == 0 ? 2 : move[size_t(i * width + (j - lo(i)))];
    if (mv == 0) {
      if (ref[size_t(i - 1)] == hyp[size_t(j - 1)]) e.matches.push_back({i - 1, j - 1});
      else ++e.substitutions;
      --i;
      --j;
    } else if (mv == 1) {
      ++e.deletions;
      --i;
    } else {
      ++e.insertions;
      --j;
    }
  }
  std::reverse(e.matches.begin(), e.matches.end());
  return e;
}

}  // namespace ha2g::asr
