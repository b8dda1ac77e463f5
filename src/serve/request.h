// Reading API requests: parameters (query string, form fields, JSON body) and uploads streamed to files
// under a size limit and a deadline, with the HTTP status each kind of bad input deserves.
#pragma once
#include <httplib.h>

#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "common/error.h"

namespace ha2g::serve {

// A request the server refuses: the status code and a one-line message for {"error": ...}.
class HttpError : public std::runtime_error {
 public:
  HttpError(int status, const std::string& msg) : std::runtime_error(msg), status(status) {}
  int status;
};

// Room for the multipart envelope and small fields beyond the audio limit.
inline constexpr uint64_t kFormSlackBytes = uint64_t(1) << 20;

enum class StreamMode { none, ndjson, sse };

// Everything a client may set for one generation (both endpoints; the say-only ones are ignored by
// /v1/gestures, which refuses them as unknown).
struct GenParams {
  std::string speaker = "random";
  uint64_t seed = 0;
  bool seed_given = false;  // false: the server draws one (and reports it)
  std::string format = "json";
  StreamMode stream = StreamMode::none;
  std::string resampler = "resampy";
  std::string bone_lengths = "published";
  bool trim = true;
  // /v1/gestures words without timings: a transcript to align, else recognition unless asr is off
  std::string transcript;
  bool asr = true;
  // /v1/say
  std::string text, voice = "en-us";
  int rate = 160;
  bool audio_base64 = false;  // the JSON answer carries the speech as base64 besides its URL
};

// /v1/gestures: query parameters and non-file form fields (a field wins over the same query parameter).
// HttpError 400 on an unknown name or a bad value.
GenParams parse_params(const httplib::Request& req, const std::vector<std::pair<std::string, std::string>>& fields);
// /v1/say: a JSON object body (plus stream/format from the query string). HttpError 400/413.
GenParams parse_say_body(const httplib::Request& req, const std::string& body);

struct UploadLimits {
  uint64_t max_audio_bytes = uint64_t(50) << 20;
  uint64_t max_words_bytes = uint64_t(16) << 20;
  uint64_t max_field_bytes = uint64_t(64) << 10;
  std::chrono::steady_clock::time_point deadline = std::chrono::steady_clock::time_point::max();
  int read_timeout_s = 10;
};

struct Upload {
  std::string audio_path;  // the audio bytes, in a file the server named (never the client's name)
  std::string audio_name;  // the client's file name reduced to a safe base name, for information only
  uint64_t audio_bytes = 0;
  std::string words_text, words_name;
  std::vector<std::pair<std::string, std::string>> fields;
};

// Streams the body into `dir`: multipart/form-data (parts "audio" — or "file" — and "words"; other parts
// are fields) or the raw body as the audio. HttpError: 400 no audio / malformed or truncated body,
// 408 past the deadline or stalled, 413 over a limit.
Upload read_upload(const httplib::Request& req, const httplib::ContentReader& reader, const std::string& dir,
                   const UploadLimits& lim);
// A small body into memory (HttpError 413 beyond `max_bytes`, 400/408 when unreadable).
std::string read_small_body(const httplib::Request& req, const httplib::ContentReader& reader, size_t max_bytes,
                            int read_timeout_s);

// The base name of a client-supplied file name: no directories, no control characters, ≤ 100 bytes.
std::string safe_file_name(const std::string& name);

// An input Error as an API message: the CLI's option names ("--speaker") become parameter names.
std::string api_message(const Error& e);

std::string fmt_seconds(double s);  // "612.3 s"
std::string fmt_bytes(uint64_t n);  // "2.0 GB"

}  // namespace ha2g::serve
