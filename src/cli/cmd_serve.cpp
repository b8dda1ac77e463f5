// `ha2g serve`: the HTTP API and the browser page (src/serve/), with a graceful stop on SIGTERM/SIGINT.
#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <thread>

#include "cli/asr_args.h"
#include "cli/command.h"
#include "common/error.h"
#include "serve/server.h"

namespace ha2g::cli {
namespace {

int g_signal_pipe[2] = {-1, -1};
std::atomic<int> g_signals{0};

// Async-signal-safe: the first signal wakes the watcher thread; a second one ends the process at once.
extern "C" void on_stop_signal(int) {
  if (g_signals.fetch_add(1) >= 1) {
    static const char msg[] = "ha2g serve: second signal, exiting without waiting\n";
    (void)!::write(2, msg, sizeof msg - 1);
    ::_exit(1);
  }
  const char c = 1;
  (void)!::write(g_signal_pipe[1], &c, 1);
}

bool is_loopback(const std::string& host) {
  return host == "127.0.0.1" || host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

Command serve_cmd(
    "serve",
    {"[--host H] [--port N] [--model M] [--token T] [--max-seconds S] [--workers N] [--queue N]",
     "HTTP API and browser page: gestures for uploaded speech (any audio or video file) or text, streamed per 2-s chunk",
     "ha2g serve --port 8080   then open http://127.0.0.1:8080/ (API: docs/api.md)"},
    "Serve the gesture API and the browser page over HTTP, with one model loaded once.\n"
    "  POST /v1/gestures (audio upload), POST /v1/say (text), ?stream=1 for frames as each 2-s chunk is done,\n"
    "  GET /v1/model, /v1/health, /metrics, and the page at / (3D view, speech playback, upload/say/record).",
    [](CLI::App& app) {
      auto o = std::make_shared<serve::ServeOptions>();
      auto quiet = std::make_shared<bool>(false);
      auto asr_args = std::make_shared<AsrArgs>();
      app.add_option("--host", o->host, "address to listen on (loopback by default; 0.0.0.0 = every interface)")
          ->default_val("127.0.0.1");
      app.add_option("--port", o->port, "TCP port (0 = any free port, printed at start)")->default_val(8080);
      app.add_option("--model", o->model_path,
                     "model file (.safetensors); default: $HA2G_MODEL or models/ha2g_default.safetensors");
      app.add_option("--device", o->device, "cpu | cuda | cuda:N")->default_val("cpu");
      app.add_option("--token", o->token,
                     "require 'Authorization: Bearer TOKEN' on every API call (default: $HA2G_TOKEN if set)");
      app.add_option("--max-upload-mb", o->max_upload_mb, "largest audio upload in MB; bigger bodies get 413 unread")
          ->default_val(50);
      app.add_option("--max-seconds", o->max_seconds, "longest speech in seconds (413 beyond)")->default_val(600);
      app.add_option("--workers", o->workers, "generations that run at the same time")->default_val(1);
      app.add_option("--queue", o->queue, "generations that may wait; beyond, requests get 503 with Retry-After")
          ->default_val(16);
      app.add_option("--threads", o->threads, "CPU threads for the model (0 = all cores)")->default_val(0);
      app.add_option("--temp-dir", o->temp_dir,
                     "where the server's private temporary folder goes (default: $TMPDIR or /tmp); removed at exit");
      app.add_option("--web-dir", o->web_dir, "the page's files (default: found beside the binary or in the source tree)");
      app.add_option("--three-dir", o->three_dir, "three.js folder (default: $HA2G_THREE_DIR or /usr/share/javascript/three)");
      app.add_option("--read-timeout", o->read_timeout_s, "seconds a connection may stall (slow clients are dropped)")
          ->default_val(10);
      app.add_option("--upload-timeout", o->upload_timeout_s, "seconds a whole request body may take")->default_val(120);
      app.add_option("--keep-results", o->keep_results, "finished results kept for download")->default_val(16);
      app.add_option("--results-ttl", o->results_ttl_s, "seconds a finished result is kept")->default_val(3600);
      app.add_option("--shutdown-timeout", o->shutdown_timeout_s,
                     "on SIGTERM, seconds to wait for in-flight requests before closing")
          ->default_val(300);
      app.add_option("--allow-origin", o->allow_origin, "CORS: let pages from this origin call the API (e.g. '*')");
      add_asr_options(app, *asr_args);  // for uploads without word timings (recognized or aligned)
      app.add_flag("-q,--quiet", *quiet, "no per-request log lines");
      return [o, quiet, asr_args]() {
        serve::ServeOptions opt = *o;
        opt.asr = asr_options_from(*asr_args, opt.threads);
        opt.log = !*quiet;
        if (opt.token.empty())
          if (const char* t = std::getenv("HA2G_TOKEN"); t && *t) opt.token = t;
        if (!is_loopback(opt.host) && opt.token.empty())
          std::fprintf(stderr, "warning: listening on %s without --token: anyone who can reach it can use it\n",
                       opt.host.c_str());
        serve::GestureServer server(opt);
        server.bind();

        require(::pipe2(g_signal_pipe, O_CLOEXEC) == 0, "serve", "cannot create a pipe");
        struct sigaction sa {};
        sa.sa_handler = on_stop_signal;
        sigemptyset(&sa.sa_mask);
        sa.sa_flags = SA_RESTART;
        ::sigaction(SIGTERM, &sa, nullptr);
        ::sigaction(SIGINT, &sa, nullptr);
        std::thread watcher([&server] {
          char c = 0;
          while (::read(g_signal_pipe[0], &c, 1) < 0 && errno == EINTR) {
          }
          if (c != 1) return;  // run() ended by itself
          std::fprintf(stderr, "ha2g serve: stopping: finishing the requests in flight (signal again to quit now)\n");
          server.shutdown();
        });

        std::printf("ha2g serve: listening on %s (%s)\n", server.url().c_str(), server.describe().c_str());
        std::printf("ha2g serve: open %s/ in a browser; API: docs/api.md\n", server.url().c_str());
        std::fflush(stdout);
        server.run();
        const char c = 2;
        (void)!::write(g_signal_pipe[1], &c, 1);
        watcher.join();
        std::printf("ha2g serve: stopped\n");
        return 0;
      };
    });

}  // namespace
}  // namespace ha2g::cli
