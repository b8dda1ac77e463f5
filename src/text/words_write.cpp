// Word-timing writers: JSON, TSV and Praat TextGrid, each readable by load_words.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>
#include <sstream>

#include "common/atomic_file.h"
#include "common/error.h"
#include "text/words.h"

namespace ha2g {
namespace {

std::string secs(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", std::isfinite(v) ? v : 0.0);
  return b;
}

// TextGrid strings double their quotes; TSV fields cannot hold tabs or newlines.
std::string praat_quote(const std::string& s) {
  std::string o = "\"";
  for (char c : s) o += c == '"' ? std::string("\"\"") : std::string(1, c);
  return o + "\"";
}

std::string tsv_field(const nlohmann::json& v) {
  std::string s = v.is_string() ? v.get<std::string>() : v.is_null() ? std::string() : v.dump();
  if (v.is_number_float()) s = secs(v.get<double>());
  for (char& c : s)
    if (c == '\t' || c == '\n' || c == '\r') c = ' ';
  return s;
}

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

std::string format_words(const std::vector<Word>& words, const WordWriteOptions& o) {
  const bool has_extra = o.extra.is_array();
  require(!has_extra || o.extra.size() == words.size(), "words", "extra fields must have one entry per word");
  auto extra_of = [&](size_t i) -> const nlohmann::json& {
    static const nlohmann::json empty = nlohmann::json::object();
    return has_extra && o.extra[i].is_object() ? o.extra[i] : empty;
  };
  std::ostringstream s;
  if (o.format == WordFormat::kTsv) {
    std::vector<std::string> keys;  // extra columns in first-seen order
    std::set<std::string> seen;
    for (size_t i = 0; i < words.size(); ++i)
      for (const auto& [k, v] : extra_of(i).items())
        if (seen.insert(k).second) keys.push_back(k);
    s << "start\tend\tword";
    for (const auto& k : keys) s << '\t' << k;
    s << '\n';
    for (size_t i = 0; i < words.size(); ++i) {
      s << secs(words[i].start) << '\t' << secs(words[i].end) << '\t' << tsv_field(words[i].word);
      for (const auto& k : keys) s << '\t' << (extra_of(i).contains(k) ? tsv_field(extra_of(i)[k]) : "");
      s << '\n';
    }
    return s.str();
  }
  if (o.format == WordFormat::kTextGrid) {
    double xmax = std::max(0.0, o.duration);
    for (const Word& w : words) xmax = std::max(xmax, w.end);
    // Intervals must tile [0, xmax]: gaps become empty intervals; overlaps are cut at the next start.
    struct Iv {
      double a, b;
      std::string text;
    };
    std::vector<Iv> iv;
    double t = 0;
    for (size_t i = 0; i < words.size(); ++i) {
      double a = std::max(t, words[i].start), b = words[i].end;
      if (i + 1 < words.size()) b = std::min(b, words[i + 1].start);
      if (b <= a) continue;  // a zero-length word cannot be an interval
      if (a > t) iv.push_back({t, a, ""});
      iv.push_back({a, b, words[i].word});
      t = b;
    }
    if (xmax > t || iv.empty()) iv.push_back({t, std::max(xmax, t), ""});
    s << "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = 0\nxmax = " << secs(xmax)
      << "\ntiers? <exists>\nsize = 1\nitem []:\n    item [1]:\n        class = \"IntervalTier\"\n"
      << "        name = \"words\"\n        xmin = 0\n        xmax = " << secs(xmax)
      << "\n        intervals: size = " << iv.size() << "\n";
    for (size_t i = 0; i < iv.size(); ++i)
      s << "        intervals [" << i + 1 << "]:\n            xmin = " << secs(iv[i].a)
        << "\n            xmax = " << secs(iv[i].b) << "\n            text = " << praat_quote(iv[i].text) << "\n";
    return s.str();
  }
  nlohmann::json j = o.meta.is_object() ? o.meta : nlohmann::json::object();
  nlohmann::json arr = nlohmann::json::array();
  for (size_t i = 0; i < words.size(); ++i) {
    // Rounded to the millisecond like the other formats, so every format reads back the same times.
    nlohmann::json w{{"word", words[i].word},
                     {"start", std::round(words[i].start * 1000.0) / 1000.0},
                     {"end", std::round(words[i].end * 1000.0) / 1000.0}};
    for (const auto& [k, v] : extra_of(i).items()) w[k] = v;
    arr.push_back(std::move(w));
  }
  j["words"] = std::move(arr);
  return j.dump(1) + "\n";
}

void write_words(const std::string& path, const std::vector<Word>& words, WordWriteOptions o) {
  if (o.format == WordFormat::kAuto) {
    const std::string ext = lower(std::filesystem::path(path).extension().string());
    o.format = ext == ".textgrid"                 ? WordFormat::kTextGrid
               : (ext == ".tsv" || ext == ".txt") ? WordFormat::kTsv
                                                  : WordFormat::kJson;
  }
  write_bytes_atomic(path, format_words(words, o));
}

}  // namespace ha2g
