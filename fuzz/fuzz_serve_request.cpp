// libFuzzer target: the server's request parsing (query parameters, form fields, the /v1/say JSON body,
// client file names) accepts or refuses with serve::HttpError, never anything else.
// The first byte picks the parser; the rest is the input.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "seeds.h"
#include "serve/request.h"

namespace {
ha2g::fuzz::Seeds make_seeds() {
  return {{"say.json", std::string(1, char(0)) + "{\"text\": \"Hello there.\", \"voice\": \"en-us\", \"seed\": 7, "
                                                 "\"speaker\": 2, \"stream\": true, \"audio\": \"base64\"}"},
          {"say_bad.json", std::string(1, char(0)) + "{\"text\": 5, \"rate\": 1e400}"},
          {"fields.txt", std::string(1, char(1)) + "seed=12\nformat=bvh\nstream=sse\nspeaker=random\ntrim=false\n"},
          {"fields_bad.txt", std::string(1, char(1)) + "seed=-1\nresampler=nope\n\xff=\n"},
          {"name.txt", std::string(1, char(2)) + "../../etc/passwd\x01\x7f.wav"}};
}
}  // namespace

HA2G_FUZZ_SEEDS(make_seeds)

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  httplib::Request req;
  try {
    switch (data[0] % 3) {
      case 0:
        (void)ha2g::serve::parse_say_body(req, text);
        break;
      case 1: {
        // "key=value" lines: the first half as query parameters, the rest as form fields.
        std::vector<std::pair<std::string, std::string>> fields;
        std::istringstream in(text);
        int i = 0;
        for (std::string line; std::getline(in, line); ++i) {
          const auto eq = line.find('=');
          std::string k = line.substr(0, eq), v = eq == std::string::npos ? "" : line.substr(eq + 1);
          if (i % 2) req.params.emplace(k, v);
          else fields.emplace_back(k, v);
        }
        (void)ha2g::serve::parse_params(req, fields);
        break;
      }
      default: {
        const std::string n = ha2g::serve::safe_file_name(text);
        if (n.empty() || n.find('/') != std::string::npos || n == "." || n == "..") __builtin_trap();
      }
    }
  } catch (const ha2g::serve::HttpError&) {
  }
  return 0;
}
