// `ha2g serve`: an HTTP/1.1 server (cpp-httplib) with one model loaded once and shared by a bounded pool
// of generation workers — the JSON/file API of `generate` and `say`, NDJSON/SSE streaming of frames as
// each 2-s chunk is generated, downloads of finished results, Prometheus metrics, and the browser page.
#pragma once
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "asr/options.h"

namespace ha2g::serve {

struct ServeOptions {
  std::string host = "127.0.0.1";  // loopback unless asked otherwise
  int port = 8080;                 // 0: any free port (bind() returns it)
  std::string model_path;          // empty: default_model_path()
  std::string device = "cpu";
  std::string token;               // non-empty: every API call needs "Authorization: Bearer <token>"
  int64_t max_upload_mb = 50;      // request bodies beyond this are refused before they are read (413)
  double max_seconds = 600;        // longest speech accepted (413 beyond)
  int workers = 1;                 // generations that run at once
  size_t queue = 16;               // generations that may wait; beyond: 503 with Retry-After
  int threads = 0;                 // CPU threads for the model (0: all cores)
  std::string temp_dir;            // parent of the server's private temporary folder; empty: $TMPDIR or /tmp
  std::string web_dir;             // the page's files; empty: found next to the binary / share dir / source tree
  std::string three_dir;           // three.js (build/three.min.js, examples/js/controls/OrbitControls.js);
                                   // empty: $HA2G_THREE_DIR or /usr/share/javascript/three
  int read_timeout_s = 10;         // one read or write on a connection (slow clients are cut off)
  int upload_timeout_s = 120;      // a whole request body
  size_t keep_results = 16;        // finished results kept for download
  double results_ttl_s = 3600;     // ...for at most this long
  double shutdown_timeout_s = 300; // SIGTERM: longest wait for in-flight requests
  std::string allow_origin;        // CORS: value of Access-Control-Allow-Origin (empty: same origin only)
  bool log = true;                 // one line per request on stderr
  asr::AsrOptions asr;             // recognition / alignment of uploads without word timings
};

class GestureServer {
 public:
  // Loads the model, finds the page's files and creates the temporary folder. Error (one line) when the
  // model cannot be loaded or an option is out of range.
  explicit GestureServer(const ServeOptions& opt);
  ~GestureServer();  // removes the temporary folder
  GestureServer(const GestureServer&) = delete;
  GestureServer& operator=(const GestureServer&) = delete;

  // Binds host:port; returns the port (the chosen one for port 0). Error when the address is taken.
  int bind();
  // Serves until shutdown() has finished draining; then waits for queued jobs. Blocks the caller.
  void run();
  // Graceful stop, from any thread: new API requests get 503, in-flight ones (streams included) finish
  // (at most shutdown_timeout_s), then the listener closes and run() returns.
  void shutdown();

  // "http://127.0.0.1:8080" once bound.
  std::string url() const;
  // One line about the model, workers and limits (printed at start-up).
  std::string describe() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace ha2g::serve
