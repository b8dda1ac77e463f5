// Request parameters and upload streaming with limits (see request.h).
#include "serve/request.h"

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <fstream>

#include <nlohmann/json.hpp>

#include "audio/resample.h"

namespace ha2g::serve {
namespace {

using Clock = std::chrono::steady_clock;

bool parse_bool(const std::string& key, const std::string& v) {
  if (v == "1" || v == "true" || v == "yes" || v == "on") return true;
  if (v == "0" || v == "false" || v == "no" || v == "off" || v.empty()) return false;
  throw HttpError(400, key + ": expected true or false, got '" + v + "'");
}

void set_param(GenParams& p, const std::string& key, const std::string& v, bool say) {
  if (key == "speaker") {
    if (v.empty() || v.size() > 200) throw HttpError(400, "speaker: expected an id, a speaker name or random");
    p.speaker = v;
  } else if (key == "seed") {
    if (v == "random" || v.empty()) {
      p.seed_given = false;
      return;
    }
    char* end = nullptr;
    errno = 0;
    unsigned long long s = std::strtoull(v.c_str(), &end, 10);
    if (v[0] < '0' || v[0] > '9' || !end || *end || errno == ERANGE)
      throw HttpError(400, "seed: expected an integer 0..18446744073709551615 or random, got '" + v + "'");
    p.seed = s;
    p.seed_given = true;
  } else if (key == "format") {
    if (v != "json" && v != "npy" && v != "bvh" && v != "mp4")
      throw HttpError(400, "format: expected json, npy, bvh or mp4, got '" + v + "'");
    p.format = v;
  } else if (key == "stream") {
    if (v == "sse")
      p.stream = StreamMode::sse;
    else if (v == "ndjson")
      p.stream = StreamMode::ndjson;
    else
      p.stream = parse_bool(key, v) ? StreamMode::ndjson : StreamMode::none;
  } else if (key == "resampler" && !say) {
    try {
      parse_resampler(v, "resampler");
    } catch (const Error& e) {
      throw HttpError(400, e.what());
    }
    p.resampler = v;
  } else if (key == "bone_lengths") {
    // The names parse_bone_lengths() takes (checked here so request parsing needs no render code).
    if (v != "published" && v != "rigid")
      throw HttpError(400, "bone_lengths: expected published or rigid, got '" + v + "'");
    p.bone_lengths = v;
  } else if (key == "trim") {
    p.trim = parse_bool(key, v);
  } else if (!say && key == "transcript") {
    // The text itself (never a path on the server); a form field, so bounded by max_field_bytes.
    if (v.find_first_not_of(" \t\r\n") == std::string::npos) throw HttpError(400, "transcript: empty");
    p.transcript = v;
  } else if (!say && key == "asr") {
    p.asr = parse_bool(key, v);
  } else if (say && key == "voice") {
    // espeak-ng voice names: letters, digits and - _ + only (nothing that reaches a path or a shell).
    static const char* kVoiceChars = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_+";
    if (v.empty() || v.size() > 40 || v.find_first_not_of(kVoiceChars) != std::string::npos)
      throw HttpError(400, "voice: expected an espeak-ng voice name such as en-us, got '" + v + "'");
    p.voice = v;
  } else if (say && key == "rate") {
    char* end = nullptr;
    long r = std::strtol(v.c_str(), &end, 10);
    if (v.empty() || !end || *end || r < 80 || r > 450) throw HttpError(400, "rate: expected 80..450 words per minute");
    p.rate = int(r);
  } else if (say && key == "audio") {
    if (v != "url" && v != "base64") throw HttpError(400, "audio: expected url or base64, got '" + v + "'");
    p.audio_base64 = v == "base64";
  } else {
    throw HttpError(400, "unknown parameter '" + key.substr(0, 64) + "' (expected speaker, seed, format, stream, " +
                             (say ? "voice, rate, audio, " : "resampler, transcript, asr, ") + "bone_lengths, trim" +
                             (say ? "" : "; the audio goes in a part named 'audio', word timings in 'words'") + ")");
  }
}

std::string json_scalar(const std::string& key, const nlohmann::json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_number_unsigned()) return std::to_string(v.get<uint64_t>());
  if (v.is_number_integer()) return std::to_string(v.get<int64_t>());
  throw HttpError(400, key + ": expected a string, an integer or a boolean");
}

// Turns a failed read into the right status: stalled past the read timeout → 408, otherwise 400.
[[noreturn]] void read_failed(Clock::time_point last_data, int read_timeout_s) {
  const double idle = std::chrono::duration<double>(Clock::now() - last_data).count();
  if (idle >= read_timeout_s - 0.5)
    throw HttpError(408, "the request body stalled for " + std::to_string(read_timeout_s) + " s and was dropped");
  throw HttpError(400, "the request body could not be read (truncated upload or malformed multipart form)");
}

}  // namespace

GenParams parse_params(const httplib::Request& req, const std::vector<std::pair<std::string, std::string>>& fields) {
  GenParams p;
  for (const auto& [k, v] : req.params) set_param(p, k, v, false);
  for (const auto& [k, v] : fields) set_param(p, k, v, false);
  if (p.stream == StreamMode::ndjson && req.get_header_value("Accept").find("text/event-stream") != std::string::npos)
    p.stream = StreamMode::sse;
  return p;
}

GenParams parse_say_body(const httplib::Request& req, const std::string& body) {
  GenParams p;
  for (const auto& [k, v] : req.params) set_param(p, k, v, true);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(body);
  } catch (const nlohmann::json::exception& e) {  // parse errors, numbers out of range
    throw HttpError(400, std::string("malformed JSON: ") + e.what());
  }
  if (!j.is_object()) throw HttpError(400, "the body must be a JSON object such as {\"text\": \"Hello\"}");
  if (!j.contains("text") || !j["text"].is_string())
    throw HttpError(400, "\"text\" is missing: send {\"text\": \"what to say\"}");
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it.key() == "text") continue;
    set_param(p, it.key(), json_scalar(it.key(), it.value()), true);
  }
  p.text = j["text"].get<std::string>();
  if (p.text.find_first_not_of(" \t\r\n") == std::string::npos) throw HttpError(400, "\"text\" is empty");
  if (p.text.size() > 20000) throw HttpError(413, "\"text\" is " + std::to_string(p.text.size()) +
                                                      " bytes; at most 20000 are accepted");
  if (p.stream == StreamMode::ndjson && req.get_header_value("Accept").find("text/event-stream") != std::string::npos)
    p.stream = StreamMode::sse;
  return p;
}

Upload read_upload(const httplib::Request& req, const httplib::ContentReader& reader, const std::string& dir,
                   const UploadLimits& lim) {
  Upload up;
  enum class Part { none, audio, words, field } part = Part::none;
  std::ofstream audio;
  std::string field_name, field_value;
  int status = 0;
  std::string error;
  Clock::time_point last_data = Clock::now();

  auto open_audio = [&]() {
    up.audio_path = dir + "/upload.bin";
    audio.open(up.audio_path, std::ios::binary | std::ios::trunc);
    if (!audio) {
      status = 500;
      error = "cannot write the upload to the server's temporary folder";
      return false;
    }
    return true;
  };
  uint64_t total = 0;
  auto take = [&](const char* data, size_t n, Part where) {
    last_data = Clock::now();
    if (last_data > lim.deadline) {
      status = 408;
      error = "the upload took too long (the server's upload timeout)";
      return false;
    }
    // Over a limit: the rest of a body whose declared length passed the header check is read and dropped,
    // so the client gets the 413 instead of a reset connection; past that bound (chunked bodies) stop.
    total += n;
    if (status) return status == 413 && total <= lim.max_audio_bytes + kFormSlackBytes;
    switch (where) {
      case Part::audio:
        up.audio_bytes += n;
        if (up.audio_bytes > lim.max_audio_bytes) {
          status = 413;
          error = "the audio is larger than " + fmt_bytes(lim.max_audio_bytes) + " (--max-upload-mb)";
          return true;
        }
        audio.write(data, std::streamsize(n));
        if (!audio) {
          status = 507;
          error = "the server's temporary folder is full";
          return false;
        }
        return true;
      case Part::words:
        if (up.words_text.size() + n > lim.max_words_bytes) {
          status = 413;
          error = "the words file is larger than " + fmt_bytes(lim.max_words_bytes);
          return true;
        }
        up.words_text.append(data, n);
        return true;
      case Part::field:
        if (field_value.size() + n > lim.max_field_bytes) {
          status = 413;
          error = "form field '" + field_name.substr(0, 64) + "' is too long";
          return true;
        }
        field_value.append(data, n);
        return true;
      case Part::none:
        return true;
    }
    return true;
  };
  auto end_part = [&]() {
    if (part == Part::field) up.fields.emplace_back(field_name, field_value);
    part = Part::none;
  };

  bool ok;
  if (req.is_multipart_form_data()) {
    ok = reader(
        [&](const httplib::MultipartFormData& f) {
          end_part();
          if (status) return status == 413;  // draining after a limit was hit
          if (f.name == "audio" || f.name == "file") {
            if (!up.audio_path.empty()) {
              status = 400;
              error = "two audio parts: send one";
              return false;
            }
            up.audio_name = safe_file_name(f.filename);
            part = Part::audio;
            return open_audio();
          }
          if (f.name == "words") {
            up.words_name = safe_file_name(f.filename.empty() ? std::string("words") : f.filename);
            part = Part::words;
            return true;
          }
          if (up.fields.size() >= 32) {
            status = 400;
            error = "too many form fields";
            return false;
          }
          field_name = f.name;
          field_value.clear();
          part = Part::field;
          return true;
        },
        [&](const char* data, size_t n) { return take(data, n, part); });
    end_part();
  } else {
    up.audio_name = "body";
    if (!open_audio()) throw HttpError(status, error);
    ok = reader([&](const char* data, size_t n) { return take(data, n, Part::audio); });
  }
  audio.close();
  if (status) throw HttpError(status, error);
  if (!ok) read_failed(last_data, lim.read_timeout_s);
  if (up.audio_path.empty() || up.audio_bytes == 0)
    throw HttpError(400, "no audio: send the file as the body, or as a multipart part named 'audio'");
  return up;
}

std::string read_small_body(const httplib::Request& req, const httplib::ContentReader& reader, size_t max_bytes,
                            int read_timeout_s) {
  (void)req;
  std::string body;
  bool too_big = false;
  Clock::time_point last = Clock::now();
  bool ok = reader([&](const char* data, size_t n) {
    last = Clock::now();
    if (body.size() + n > max_bytes) {
      too_big = true;
      return false;
    }
    body.append(data, n);
    return true;
  });
  if (too_big) throw HttpError(413, "the request body is larger than " + fmt_bytes(max_bytes));
  if (!ok) read_failed(last, read_timeout_s);
  return body;
}

std::string safe_file_name(const std::string& name) {
  std::string base = name.substr(name.find_last_of("/\\") == std::string::npos ? 0 : name.find_last_of("/\\") + 1);
  std::string out;
  for (char c : base)
    if (static_cast<unsigned char>(c) >= 0x20 && c != 0x7f) out += c;
  if (out == "." || out == "..") out.clear();
  if (out.size() > 100) out.resize(100);
  return out.empty() ? "upload" : out;
}

std::string api_message(const Error& e) {
  std::string where = e.where();
  while (!where.empty() && where[0] == '-') where.erase(0, 1);
  return where.empty() ? e.detail() : where + ": " + e.detail();
}

std::string fmt_seconds(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f s", s);
  return b;
}

std::string fmt_bytes(uint64_t n) {
  char b[32];
  if (n >= (uint64_t(1) << 30))
    std::snprintf(b, sizeof b, "%.1f GB", double(n) / double(uint64_t(1) << 30));
  else if (n >= (uint64_t(1) << 20))
    std::snprintf(b, sizeof b, "%.1f MB", double(n) / double(uint64_t(1) << 20));
  else
    std::snprintf(b, sizeof b, "%llu bytes", (unsigned long long)n);
  return b;
}

}  // namespace ha2g::serve
