// Word-timing readers (Praat TextGrid long/short text, JSON incl. Gentle, TSV), normalisation, frame slots.
#include "text/words.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "common/atomic_file.h"
#include "common/error.h"

namespace ha2g {
namespace {

std::string lower_ascii(std::string s) {
  for (char& c : s)
    if (c >= 'A' && c <= 'Z') c = char(c - 'A' + 'a');
  return s;
}

std::string trim(const std::string& s) {
  size_t a = s.find_first_not_of(" \t\r\n\f\v"), b = s.find_last_not_of(" \t\r\n\f\v");
  return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
}

std::string num_str(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

void append_utf8(std::string& out, uint32_t cp) {
  if (cp < 0x80) {
    out += char(cp);
  } else if (cp < 0x800) {
    out += char(0xC0 | (cp >> 6));
    out += char(0x80 | (cp & 0x3F));
  } else if (cp < 0x10000) {
    out += char(0xE0 | (cp >> 12));
    out += char(0x80 | ((cp >> 6) & 0x3F));
    out += char(0x80 | (cp & 0x3F));
  } else {
    out += char(0xF0 | (cp >> 18));
    out += char(0x80 | ((cp >> 12) & 0x3F));
    out += char(0x80 | ((cp >> 6) & 0x3F));
    out += char(0x80 | (cp & 0x3F));
  }
}

// Decodes UTF-8 leniently (an invalid byte becomes U+FFFD) into code points.
std::vector<uint32_t> utf8_decode(const std::string& s) {
  std::vector<uint32_t> cps;
  cps.reserve(s.size());
  for (size_t i = 0; i < s.size();) {
    unsigned char c = (unsigned char)s[i];
    int len = c < 0x80 ? 1 : (c >> 5) == 6 ? 2 : (c >> 4) == 14 ? 3 : (c >> 3) == 30 ? 4 : 0;
    if (len == 0 || i + len > s.size()) {
      cps.push_back(0xFFFD);
      ++i;
      continue;
    }
    uint32_t cp = len == 1 ? c : len == 2 ? (c & 0x1F) : len == 3 ? (c & 0x0F) : (c & 0x07);
    bool ok = true;
    for (int k = 1; k < len; ++k) {
      unsigned char d = (unsigned char)s[i + k];
      if ((d >> 6) != 2) ok = false;
      cp = (cp << 6) | (d & 0x3F);
    }
    if (!ok) {
      cps.push_back(0xFFFD);
      ++i;
      continue;
    }
    cps.push_back(cp);
    i += size_t(len);
  }
  return cps;
}

// Praat writes non-ASCII TextGrids as UTF-16 with a BOM; everything else is read as UTF-8.
std::string to_utf8(const std::string& raw) {
  if (raw.size() >= 3 && (unsigned char)raw[0] == 0xEF && (unsigned char)raw[1] == 0xBB && (unsigned char)raw[2] == 0xBF)
    return raw.substr(3);
  if (raw.size() >= 2) {
    unsigned char b0 = (unsigned char)raw[0], b1 = (unsigned char)raw[1];
    bool le = b0 == 0xFF && b1 == 0xFE, be = b0 == 0xFE && b1 == 0xFF;
    if (le || be) {
      std::string out;
      for (size_t i = 2; i + 1 < raw.size(); i += 2) {
        uint32_t u = le ? ((unsigned char)raw[i] | ((unsigned char)raw[i + 1] << 8))
                        : (((unsigned char)raw[i] << 8) | (unsigned char)raw[i + 1]);
        if (u >= 0xD800 && u < 0xDC00 && i + 3 < raw.size()) {
          uint32_t v = le ? ((unsigned char)raw[i + 2] | ((unsigned char)raw[i + 3] << 8))
                          : (((unsigned char)raw[i + 2] << 8) | (unsigned char)raw[i + 3]);
          if (v >= 0xDC00 && v < 0xE000) {
            u = 0x10000 + ((u - 0xD800) << 10) + (v - 0xDC00);
            i += 2;
          }
        }
        append_utf8(out, u);
      }
      return out;
    }
  }
  return raw;
}

// NFD-then-drop-combining-marks for Latin-1 and Latin Extended-A letters ('?' = no decomposition).
char fold_latin(uint32_t cp) {
  static const char* k00C0 = "AAAAAA?CEEEEIIII?NOOOOO??UUUUY??aaaaaa?ceeeeiiii?nooooo??uuuuy?y";
  static const char* k0100 =
      "AaAaAaCcCcCcCcDd??EeEeEeEeEeGgGgGgGgHh??IiIiIiIiI???JjKk?LlLlLl????NnNnNn???OoOoOo??RrRrRrSsSsSsSsTtTt??"
      "UuUuUuUuUuUuWwYyYZzZzZz?";
  if (cp >= 0xC0 && cp <= 0xFF) return k00C0[cp - 0xC0];
  if (cp >= 0x100 && cp <= 0x17F) return k0100[cp - 0x100];
  return '?';
}

bool is_silence_marker(const std::string& raw) {
  std::string t = lower_ascii(trim(raw));
  if (t == "sil" || t == "sp" || t == "spn") return true;
  return t.size() >= 2 && t.front() == '<' && t.back() == '>';
}

// ---------------- TextGrid ----------------

struct Token {
  enum Kind { kNumber, kString, kFlag } kind;
  std::string text;
  double number = 0;
};

// Praat's text format is a stream of numbers, "strings" ("" escapes a quote) and <flags>; labels such as
// `xmin =`, `intervals [3]:` and `! comments` are ignored. The short format is the same without labels.
// Tokens are produced one at a time (no token list): memory stays with the words kept, not the file's
// token count, and every count in the file is checked against the bytes that remain.
class TokenReader {
 public:
  TokenReader(const std::string& s, const std::string& src) : s_(s), src_(src) {}

  const Token& next(Token::Kind kind, const char* what) {
    require(lex(), src_, std::string("TextGrid truncated: expected ") + what);
    require(tok_.kind == kind, src_, std::string("malformed TextGrid: expected ") + what + ", got '" + tok_.text + "'");
    return tok_;
  }
  double number(const char* what) {
    double v = next(Token::kNumber, what).number;
    require(std::isfinite(v), src_, std::string("non-finite ") + what + " in TextGrid");
    return v;
  }
  int64_t count(const char* what, int64_t per_item) {
    double v = number(what);
    require(v >= 0 && v == std::floor(v), src_, std::string("invalid ") + what + " " + num_str(v));
    // Each item needs at least `per_item` more tokens of at least one byte: absurd counts are refused
    // before looping.
    require(v * double(per_item) <= double(s_.size() - i_), src_,
            std::string("TextGrid truncated: ") + what + " " + num_str(v) + " exceeds the data");
    return int64_t(v);
  }
  std::string string(const char* what) { return next(Token::kString, what).text; }
  std::string flag(const char* what) { return next(Token::kFlag, what).text; }

 private:
  // The next token into tok_; false at the end of the text.
  bool lex() {
    const std::string& s = s_;
    const size_t n = s.size();
    size_t& i = i_;
    while (i < n) {
      char c = s[i];
      if (c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v') {
        ++i;
      } else if (c == '!') {
        while (i < n && s[i] != '\n') ++i;
      } else if (c == '"') {
        std::string str;
        ++i;
        bool closed = false;
        while (i < n) {
          if (s[i] == '"') {
            if (i + 1 < n && s[i + 1] == '"') {
              str += '"';
              i += 2;
              continue;
            }
            ++i;
            closed = true;
            break;
          }
          str += s[i++];
        }
        require(closed, src_, "unterminated string in TextGrid");
        tok_ = {Token::kString, std::move(str), 0};
        return true;
      } else if (c == '<') {
        size_t e = s.find('>', i);
        require(e != std::string::npos && e - i < 64, src_, "malformed <flag> in TextGrid");
        tok_ = {Token::kFlag, s.substr(i + 1, e - i - 1), 0};
        i = e + 1;
        return true;
      } else if (c == '[') {
        size_t e = s.find(']', i);
        require(e != std::string::npos, src_, "unterminated [ in TextGrid");
        i = e + 1;
      } else if ((c >= '0' && c <= '9') || ((c == '-' || c == '+' || c == '.') && i + 1 < n &&
                                            ((s[i + 1] >= '0' && s[i + 1] <= '9') || s[i + 1] == '.'))) {
        const char* start = s.c_str() + i;
        char* end = nullptr;
        double v = std::strtod(start, &end);
        require(end != start, src_, "malformed number in TextGrid");
        tok_ = {Token::kNumber, std::string(start, size_t(std::min<ptrdiff_t>(end - start, 64))), v};
        i += size_t(end - start);
        return true;
      } else {
        while (i < n && !std::isspace((unsigned char)s[i]) && s[i] != '"') ++i;  // a label
      }
    }
    return false;
  }

  const std::string& s_;
  std::string src_;
  size_t i_ = 0;
  Token tok_{Token::kFlag, "", 0};
};

struct Tier {
  std::string name;
  bool interval = true;
  std::vector<Word> items;
};

}  // namespace

std::string normalize_string(const std::string& s0) {
  // lower().strip(), unicode_to_ascii (accents dropped), isolate ",.!?", drop apostrophes,
  // other non-letters → space, collapse spaces, strip.
  std::vector<uint32_t> cps = utf8_decode(trim(s0));
  std::string a;
  for (uint32_t cp : cps) {
    if (cp < 0x80) {
      a += char(cp);
    } else {
      char f = fold_latin(cp);
      a += f == '?' ? '\x01' : f;  // \x01: a non-ASCII character without decomposition (→ space below)
    }
  }
  a = lower_ascii(a);
  std::string b;
  for (char c : a) {
    if (c == ',' || c == '.' || c == '!' || c == '?') {
      b += ' ';
      b += c;
      b += ' ';
    } else if (c != '\'') {
      b += c;
    }
  }
  std::string out;
  bool space = false;
  for (char c : b) {
    bool keep = (c >= 'a' && c <= 'z') || c == ',' || c == '.' || c == '!' || c == '?';
    if (keep) {
      if (space && !out.empty()) out += ' ';
      space = false;
      out += c;
    } else {
      space = true;
    }
  }
  return out;
}

std::string normalize_word(const std::string& s) {
  std::string n = normalize_string(s), out;
  bool space = false;
  for (char c : n) {
    if (c == ',' || c == '.' || c == '!' || c == '?' || c == ' ') {
      space = true;
      continue;
    }
    if (space && !out.empty()) out += ' ';
    space = false;
    out += c;
  }
  return out;
}

std::vector<Word> parse_textgrid(const std::string& raw, const std::string& source, const std::string& tier) {
  const std::string text = to_utf8(raw);
  require(text.rfind("ooBinaryFile", 0) != 0, source, "binary TextGrid files are not supported (save as text)");
  TokenReader r(text, source);
  std::string file_type = r.string("File type");
  require(file_type == "ooTextFile" || file_type == "ooTextFile short", source,
          "not a Praat text file (File type \"" + file_type + "\")");
  std::string cls = r.string("Object class");
  require(cls == "TextGrid", source, "not a TextGrid (Object class \"" + cls + "\")");
  r.number("xmin");
  r.number("xmax");
  std::vector<Tier> tiers;
  if (r.flag("tiers?") == "exists") {
    int64_t n_tiers = r.count("tier count", 5);
    for (int64_t t = 0; t < n_tiers; ++t) {
      Tier tr;
      std::string klass = r.string("tier class");
      require(klass == "IntervalTier" || klass == "TextTier", source, "unknown tier class \"" + klass + "\"");
      tr.interval = klass == "IntervalTier";
      tr.name = r.string("tier name");
      r.number("tier xmin");
      r.number("tier xmax");
      int64_t n_items = r.count("interval count", tr.interval ? 3 : 2);
      // Only the items of a tier that can be picked below are kept (the rest is parsed and dropped).
      const std::string lname = lower_ascii(tr.name);
      bool have_interval = false;
      for (const Tier& t : tiers) have_interval = have_interval || (t.interval && !t.items.empty());
      const bool keep = !tier.empty() ? lname == lower_ascii(tier)
                                      : tr.interval && (lname == "words" || lname == "word" || !have_interval);
      for (int64_t k = 0; k < n_items; ++k) {
        Word w;
        w.start = r.number("interval xmin");
        w.end = tr.interval ? r.number("interval xmax") : w.start;
        w.word = r.string("interval text");
        if (keep) tr.items.push_back(std::move(w));
      }
      tiers.push_back(std::move(tr));
    }
  }
  const Tier* pick = nullptr;
  std::string names;
  for (const Tier& t : tiers) names += (names.empty() ? "" : ", ") + ("\"" + t.name + "\"");
  if (!tier.empty()) {
    for (const Tier& t : tiers)
      if (lower_ascii(t.name) == lower_ascii(tier)) pick = &t;
    require(pick != nullptr, source, "no tier named \"" + tier + "\" (tiers: " + names + ")");
    require(pick->interval, source, "tier \"" + tier + "\" is a point tier, not an interval tier");
  } else {
    for (const char* want : {"words", "word"})
      for (const Tier& t : tiers)
        if (!pick && t.interval && lower_ascii(t.name) == want) pick = &t;
    for (const Tier& t : tiers)
      if (!pick && t.interval) pick = &t;
    require(pick != nullptr, source, "TextGrid has no interval tier (tiers: " + (names.empty() ? "none" : names) + ")");
  }
  std::vector<Word> out;
  for (const Word& w : pick->items)
    if (!trim(w.word).empty()) out.push_back(w);
  return out;
}

std::vector<Word> parse_words_json(const std::string& text, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    fail(source, std::string("invalid JSON: ") + e.what());
  }
  if (j.is_object()) {
    require(j.contains("words") && j["words"].is_array(), source, "JSON object without a \"words\" array");
    j = j["words"];
  }
  require(j.is_array(), source, "JSON word list must be an array or {\"words\": [...]}");
  std::vector<Word> out;
  for (size_t i = 0; i < j.size(); ++i) {
    const auto& e = j[i];
    const std::string at = "word " + std::to_string(i);
    require(e.is_object(), source, at + ": not an object");
    require(e.contains("word") && e["word"].is_string(), source, at + ": missing string \"word\"");
    // Gentle marks words it could not align (no times): skip them.
    if (e.contains("case") && e["case"].is_string() && e["case"] != "success" && !e.contains("start")) continue;
    require(e.contains("start") && e["start"].is_number() && e.contains("end") && e["end"].is_number(), source,
            at + " ('" + e["word"].get<std::string>() + "'): missing numeric \"start\"/\"end\"");
    out.push_back({e["word"].get<std::string>(), e["start"].get<double>(), e["end"].get<double>()});
  }
  return out;
}

std::vector<Word> parse_words_tsv(const std::string& text0, const std::string& source) {
  const std::string text = to_utf8(text0);
  std::vector<Word> out;
  int col_start = 0, col_end = 1, col_word = 2;
  bool first = true;
  size_t pos = 0;
  int64_t line_no = 0;
  while (pos <= text.size()) {
    size_t nl = text.find('\n', pos);
    std::string line = text.substr(pos, nl == std::string::npos ? std::string::npos : nl - pos);
    pos = nl == std::string::npos ? text.size() + 1 : nl + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (trim(line).empty() || trim(line)[0] == '#') continue;
    std::vector<std::string> f;
    for (size_t a = 0;;) {
      size_t t = line.find('\t', a);
      f.push_back(line.substr(a, t == std::string::npos ? std::string::npos : t - a));
      if (t == std::string::npos) break;
      a = t + 1;
    }
    const std::string where = source + ":" + std::to_string(line_no);
    auto parse_num = [&](const std::string& s, double* v) {
      std::string t = trim(s);
      if (t.empty()) return false;
      char* end = nullptr;
      *v = std::strtod(t.c_str(), &end);
      return end == t.c_str() + t.size();
    };
    double tmp;
    if (first) {
      first = false;
      if (f.size() >= 3 && !parse_num(f[0], &tmp)) {  // a header: map the columns by name
        col_start = col_end = col_word = -1;
        for (int c = 0; c < int(f.size()); ++c) {
          std::string h = lower_ascii(trim(f[size_t(c)]));
          if (h == "start" || h == "begin" || h == "xmin") col_start = c;
          if (h == "end" || h == "stop" || h == "xmax") col_end = c;
          if (h == "word" || h == "text" || h == "label") col_word = c;
        }
        require(col_start >= 0 && col_end >= 0 && col_word >= 0, where,
                "TSV header must name start, end and word columns");
        continue;
      }
    }
    const int need = std::max({col_start, col_end, col_word}) + 1;
    require(int(f.size()) >= need, where, "expected start<TAB>end<TAB>word, got " + std::to_string(f.size()) + " field(s)");
    Word w;
    require(parse_num(f[size_t(col_start)], &w.start), where, "invalid start time '" + f[size_t(col_start)] + "'");
    require(parse_num(f[size_t(col_end)], &w.end), where, "invalid end time '" + f[size_t(col_end)] + "'");
    w.word = f[size_t(col_word)];
    out.push_back(std::move(w));
  }
  return out;
}

std::vector<Word> shift_words(const std::vector<Word>& words, double t0) {
  std::vector<Word> out;
  for (Word w : words) {
    w.start -= t0;
    w.end -= t0;
    if (w.end <= 0) continue;
    w.start = std::max(0.0, w.start);
    out.push_back(std::move(w));
  }
  return out;
}

void validate_words(const std::vector<Word>& words, const std::string& source) {
  for (size_t i = 0; i < words.size(); ++i) {
    const Word& w = words[i];
    const std::string at = "word " + std::to_string(i) + " ('" + w.word + "')";
    require(std::isfinite(w.start) && std::isfinite(w.end), source, at + ": non-finite time");
    require(w.start >= 0, source, at + ": negative start time " + num_str(w.start));
    require(w.start <= w.end, source, at + ": start " + num_str(w.start) + " > end " + num_str(w.end));
    if (i > 0)
      require(words[i - 1].start <= w.start, source,
              at + ": not sorted (starts at " + num_str(w.start) + " before the previous word's " +
                  num_str(words[i - 1].start) + ")");
  }
}

std::vector<Word> parse_words(const std::string& text, const std::string& source, const WordReadOptions& o) {
  WordFormat fmt = o.format;
  if (fmt == WordFormat::kAuto) {
    std::string ext = lower_ascii(std::filesystem::path(source).extension().string());
    if (ext == ".textgrid")
      fmt = WordFormat::kTextGrid;
    else if (ext == ".json")
      fmt = WordFormat::kJson;
    else if (ext == ".tsv" || ext == ".tab")
      fmt = WordFormat::kTsv;
    else {
      std::string head = trim(to_utf8(text.substr(0, 4096)));
      if (head.rfind("File type", 0) == 0 || head.rfind("ooBinaryFile", 0) == 0)
        fmt = WordFormat::kTextGrid;
      else if (!head.empty() && (head[0] == '[' || head[0] == '{'))
        fmt = WordFormat::kJson;
      else
        fmt = WordFormat::kTsv;
    }
  }
  std::vector<Word> raw = fmt == WordFormat::kTextGrid ? parse_textgrid(text, source, o.tier)
                          : fmt == WordFormat::kJson   ? parse_words_json(text, source)
                                                       : parse_words_tsv(text, source);
  std::vector<Word> out;
  out.reserve(raw.size());
  for (Word& w : raw) {
    if (trim(w.word).empty() || is_silence_marker(w.word)) continue;
    if (o.normalize) {
      w.word = normalize_word(w.word);
      // Again after normalising: "SP." or "\0sp" become "sp", which this reader drops when it reads the
      // words back (found by fuzz_words' write/read round trip).
      if (w.word.empty() || is_silence_marker(w.word)) continue;
    }
    out.push_back(std::move(w));
  }
  validate_words(out, source);
  return out;
}

std::vector<Word> load_words(const std::string& path, const WordReadOptions& o) {
  // 64 MiB is a TextGrid of days of speech; the cap bounds what the parsers below can be asked to hold.
  return parse_words(read_file(path, size_t(64) << 20), path, o);
}

std::vector<int64_t> frame_word_slots(const std::vector<Word>& words,
                                      const std::function<int64_t(const std::string&)>& index_of, double t0,
                                      double t_end, int64_t n_frames, double frame_duration) {
  require(n_frames >= 0 && n_frames <= (int64_t(1) << 26), "frame_word_slots", "invalid frame count");
  require(std::isfinite(frame_duration) && frame_duration > 0, "frame_word_slots", "frame duration must be > 0");
  require(std::isfinite(t0) && std::isfinite(t_end), "frame_word_slots", "window times must be finite");
  std::vector<int64_t> slots(size_t(n_frames), 0);  // PAD
  for (const Word& w : words) {
    if (!word_in_window(w, t0, t_end)) continue;
    double idx = std::max(0.0, std::floor((w.start - t0) / frame_duration));
    if (idx < double(n_frames)) slots[size_t(idx)] = index_of(w.word);
  }
  return slots;
}

}  // namespace ha2g
