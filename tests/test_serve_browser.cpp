// The page of `ha2g serve` in a real browser: headless Chromium (software WebGL) driven over the DevTools
// protocol through a pipe (no npm, no WebDriver). Types a sentence, waits for the streamed animation, checks
// that the skeleton's joints move, takes a screenshot (build/test-artifacts/serve_page.png), uploads a real
// speech file, records from the (fake) microphone and checks the downloads. Skips without Chromium.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <thread>

#include "serve_harness.h"

namespace fs = std::filesystem;
using ha2g::test::ServerProcess;
using ha2g::test::slurp_file;
using nlohmann::json;

namespace {

std::string find_chromium() {
  if (const char* e = std::getenv("HA2G_CHROMIUM"); e && *e) return e;
  for (const char* p : {"/usr/bin/chromium", "/usr/bin/chromium-browser", "/usr/bin/google-chrome"})
    if (::access(p, X_OK) == 0) return p;
  return "";
}

// A headless browser and one page, spoken to with the DevTools protocol over --remote-debugging-pipe
// (the browser reads commands from fd 3 and writes replies and events to fd 4, NUL-separated JSON).
class Browser {
 public:
  ~Browser() { quit(); }

  bool start(const std::string& exe, const std::string& profile, std::string* why) {
    int to[2], from[2];
    if (::pipe(to) != 0 || ::pipe(from) != 0) return false;
    log_ = profile + ".log";
    pid_ = ::fork();
    if (pid_ == 0) {
      // fds 3 and 4 for the browser; move the pipe ends out of the way first.
      int r = ::fcntl(to[0], F_DUPFD, 10), w = ::fcntl(from[1], F_DUPFD, 10);
      ::dup2(r, 3);
      ::dup2(w, 4);
      int lg = ::open(log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(lg, 1);
      ::dup2(lg, 2);
      for (int fd = 5; fd < 256; ++fd) ::close(fd);
      std::vector<std::string> a = {exe,
                                    "--headless=new",
                                    "--no-sandbox",
                                    "--use-angle=swiftshader",
                                    "--enable-unsafe-swiftshader",
                                    "--disable-background-networking",
                                    "--disable-component-update",
                                    "--disable-sync",
                                    "--disable-default-apps",
                                    "--disable-extensions",
                                    "--no-first-run",
                                    "--disable-quic",
                                    "--disable-dev-shm-usage",
                                    "--autoplay-policy=no-user-gesture-required",
                                    "--use-fake-ui-for-media-stream",
                                    "--use-fake-device-for-media-stream",
                                    "--window-size=1200,760",
                                    "--remote-debugging-pipe",
                                    "--user-data-dir=" + profile,
                                    "about:blank"};
      std::vector<char*> argv;
      for (auto& s : a) argv.push_back(s.data());
      argv.push_back(nullptr);
      ::execv(exe.c_str(), argv.data());
      ::_exit(127);
    }
    ::close(to[0]);
    ::close(from[1]);
    out_ = to[1];
    in_ = from[0];
    json t = call("Target.createTarget", {{"url", "about:blank"}}, false);
    if (!t.contains("targetId")) {
      *why = "the browser did not answer: " + slurp_file(log_).substr(0, 2000);
      return false;
    }
    json s = call("Target.attachToTarget", {{"targetId", t["targetId"]}, {"flatten", true}}, false);
    session_ = s.value("sessionId", "");
    return !session_.empty();
  }

  // Sends a command and waits for its reply; events that arrive meanwhile are kept in events().
  json call(const std::string& method, const json& params = json::object(), bool on_page = true, double timeout_s = 60) {
    const int id = ++next_id_;
    json m = {{"id", id}, {"method", method}, {"params", params}};
    if (on_page) m["sessionId"] = session_;
    std::string s = m.dump();
    s.push_back('\0');
    if (::write(out_, s.data(), s.size()) != ssize_t(s.size())) return json::object();
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      json r;
      if (!next_message(r, 0.2)) continue;
      if (r.contains("id") && r["id"] == id) {
        if (r.contains("error")) {
          last_error_ = r["error"].dump();
          return json::object();
        }
        return r.value("result", json::object());
      }
      events_.push_back(r);
    }
    last_error_ = "timeout waiting for " + method;
    return json::object();
  }

  // Evaluates JavaScript in the page (awaiting a promise) and returns its value.
  json eval(const std::string& expr, double timeout_s = 60) {
    json r = call("Runtime.evaluate",
                  {{"expression", expr}, {"awaitPromise", true}, {"returnByValue", true}}, true, timeout_s);
    if (r.contains("exceptionDetails")) {
      last_error_ = r["exceptionDetails"].dump();
      return nullptr;
    }
    return r.contains("result") ? r["result"].value("value", json()) : json();
  }

  // Polls a JavaScript condition until it is true.
  bool wait_for(const std::string& cond, double timeout_s) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      if (eval("Boolean(" + cond + ")") == true) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  }

  const std::string& last_error() const { return last_error_; }
  std::string log() const { return slurp_file(log_); }

  void quit() {
    if (pid_ <= 0) return;
    call("Browser.close", json::object(), false, 5);
    for (int i = 0; i < 50; ++i) {
      int st;
      if (::waitpid(pid_, &st, WNOHANG) == pid_) {
        pid_ = -1;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      int st;
      ::waitpid(pid_, &st, 0);
      pid_ = -1;
    }
    ::close(out_);
    ::close(in_);
  }

 private:
  bool next_message(json& out, double timeout_s) {
    for (;;) {
      const auto nul = buf_.find('\0');
      if (nul != std::string::npos) {
        out = json::parse(buf_.substr(0, nul), nullptr, false);
        buf_.erase(0, nul + 1);
        return true;
      }
      pollfd p{in_, POLLIN, 0};
      if (::poll(&p, 1, int(timeout_s * 1000)) <= 0) return false;
      char b[65536];
      ssize_t n = ::read(in_, b, sizeof b);
      if (n <= 0) return false;
      buf_.append(b, size_t(n));
    }
  }

  pid_t pid_ = -1;
  int out_ = -1, in_ = -1, next_id_ = 0;
  std::string session_, buf_, log_, last_error_;
  std::deque<json> events_;
};

double max_joint_motion(const json& a, const json& b) {
  double m = 0;
  if (!a.is_array() || !b.is_array() || a.size() != b.size()) return -1;
  for (size_t j = 0; j < a.size(); ++j)
    for (int k = 0; k < 3; ++k) m = std::max(m, std::abs(a[j][k].get<double>() - b[j][k].get<double>()));
  return m;
}

}  // namespace

TEST(ServeBrowser, PageSpeaksStreamsAnimatesUploadsRecordsAndDownloads) {
  const std::string chromium = find_chromium();
  if (chromium.empty()) GTEST_SKIP() << "Chromium not found (apt-get install chromium, or set HA2G_CHROMIUM): browser test skipped";
  const std::string dir = ha2g::test::temp_dir("serve_browser");
  ServerProcess srv;
  ASSERT_TRUE(srv.start(dir + "/tmp", {"--model", ha2g::test::source_dir() + "/models/ha2g_default.safetensors"}))
      << srv.log();
  Browser br;
  std::string why;
  ASSERT_TRUE(br.start(chromium, dir + "/profile", &why)) << why;
  const std::string downloads = dir + "/downloads";
  fs::create_directories(downloads);
  br.call("Browser.setDownloadBehavior", {{"behavior", "allow"}, {"downloadPath", downloads}}, false);
  br.call("Page.enable");
  br.call("Page.navigate", {{"url", srv.base_url() + "/"}});
  ASSERT_TRUE(br.wait_for("window.ha2g && ha2g.state.skeleton && ha2g.state.renderer !== 'none'", 30))
      << br.last_error() << "\n" << srv.log();
  const bool three = fs::exists("/usr/share/javascript/three/build/three.min.js");
  EXPECT_EQ(br.eval("ha2g.state.renderer"), three ? "webgl" : "canvas2d");

  // 1. Type a sentence and speak it: the frames stream in and play with the speech.
  br.eval("document.getElementById('text').focus(); document.getElementById('text').select(); true");
  br.call("Input.insertText", {{"text", "Hello from the browser test. My hands move while I am talking to you."}});
  EXPECT_EQ(br.eval("document.getElementById('text').value"),
            "Hello from the browser test. My hands move while I am talking to you.");
  br.eval("document.getElementById('say').click(); true");
  ASSERT_TRUE(br.wait_for("ha2g.state.phase === 'done'", 90))
      << br.eval("JSON.stringify({p: ha2g.state.phase, e: ha2g.state.error})") << "\n" << srv.log();
  const json st = br.eval("({n: ha2g.state.frames.length, expected: ha2g.state.summary.n_frames, "
                          "first: ha2g.state.firstFrameMs, speed: document.getElementById('speed').textContent})");
  EXPECT_EQ(st["n"], st["expected"]);
  EXPECT_GT(st["n"].get<int>(), 45);
  EXPECT_NE(st["speed"].get<std::string>().find("generated"), std::string::npos) << st.dump();
  std::printf("browser: %s\n", st.dump().c_str());

  // 2. The skeleton on screen moves: joint positions read from the rendered scene at two moments.
  // (The clock is the audio element's: on a loaded machine the browser may need a while to start it.)
  br.eval("ha2g.seek(0); ha2g.play(); true");
  ASSERT_TRUE(br.wait_for("ha2g.state.currentFrame >= 2", 30)) << br.eval("JSON.stringify(ha2g.clock())");
  const json j1 = br.eval("ha2g.jointPositions()");
  const int f1 = br.eval("ha2g.state.currentFrame").get<int>();
  ASSERT_TRUE(br.wait_for("ha2g.state.currentFrame >= " + std::to_string(f1 + 8), 30))
      << "playback must advance: " << br.eval("JSON.stringify(ha2g.clock())");
  const json j2 = br.eval("ha2g.jointPositions()");
  ASSERT_TRUE(j1.is_array() && j1.size() == 43u) << j1.dump().substr(0, 200);
  EXPECT_GT(max_joint_motion(j1, j2), 1e-3) << "the joints must move between frames";
  // The skeleton is drawn: bright pixels in the 3D canvas (the background and the floor grid are dark).
  const json drawn = br.eval(
      "(() => { const c = document.querySelector('#view canvas'); const t = document.createElement('canvas');"
      " t.width = c.width; t.height = c.height; const g = t.getContext('2d'); g.drawImage(c, 0, 0);"
      " const d = g.getImageData(0, 0, t.width, t.height).data; let n = 0;"
      " for (let i = 0; i < d.length; i += 4) if (d[i] + d[i+1] + d[i+2] > 250) n++;"
      " return n; })()");
  EXPECT_GT(drawn.get<int>(), 200) << "the skeleton must be visible in the canvas";

  // 3. Screenshot, kept as a CI artifact.
  const std::string shot_dir = ha2g::test::binary_dir() + "/test-artifacts";
  fs::create_directories(shot_dir);
  const json shot = br.call("Page.captureScreenshot", {{"format", "png"}});
  ASSERT_TRUE(shot.contains("data")) << br.last_error();
  {
    const std::string b64 = shot["data"];
    std::string png;
    int val = 0, bits = -8;
    for (unsigned char ch : b64) {
      const char* tbl = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
      const char* p = std::strchr(tbl, ch);
      if (!p || ch == 0) continue;
      val = (val << 6) + int(p - tbl);
      bits += 6;
      if (bits >= 0) {
        png.push_back(char((val >> bits) & 0xff));
        bits -= 8;
      }
    }
    std::ofstream(shot_dir + "/serve_page.png", std::ios::binary) << png;
    EXPECT_EQ(png.substr(1, 3), "PNG");
    EXPECT_GT(png.size(), 20000u);
  }

  // 4. Download JSON and BVH from the page.
  br.eval("document.querySelector('#downloads [data-ext=json]').click(); true");
  br.eval("document.querySelector('#downloads [data-ext=bvh]').click(); true");
  auto wait_file = [&](const std::string& name) {
    for (int i = 0; i < 200; ++i) {
      if (fs::exists(downloads + "/" + name) && fs::file_size(downloads + "/" + name) > 0) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  };
  ASSERT_TRUE(wait_file("gestures.json")) << "no download arrived";
  ASSERT_TRUE(wait_file("gestures.bvh"));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const json dl = json::parse(slurp_file(downloads + "/gestures.json"));
  EXPECT_EQ(dl["n_frames"], st["n"]);
  const json page_frame = br.eval("Array.from(ha2g.state.frames[10])");
  for (int k = 0; k < 3; ++k)
    EXPECT_FLOAT_EQ(page_frame[size_t(7 * 3 + k)].get<float>(), dl["keypoints"][10][7][k].get<float>());
  EXPECT_EQ(slurp_file(downloads + "/gestures.bvh").rfind("HIERARCHY", 0), 0u);

  // 5. Upload a real speech file through the file input.
  const std::string speech = ha2g::test::shared_dir().empty() ? "" : ha2g::test::shared_dir() + "/data/speech/jfk.wav";
  if (!speech.empty() && fs::exists(speech)) {
    const json doc = br.call("DOM.getDocument");
    const json node = br.call("DOM.querySelector", {{"nodeId", doc["root"]["nodeId"]}, {"selector", "#file"}});
    br.call("DOM.setFileInputFiles", {{"files", json::array({speech})}, {"nodeId", node["nodeId"]}});
    br.eval("document.getElementById('upload').click(); true");
    ASSERT_TRUE(br.wait_for("ha2g.state.phase === 'done' && ha2g.state.summary && ha2g.state.summary.audio_seconds > 10", 120))
        << br.eval("JSON.stringify({p: ha2g.state.phase, e: ha2g.state.error})");
    const json up = br.eval("({n: ha2g.state.frames.length, s: ha2g.state.summary.audio_seconds})");
    EXPECT_EQ(up["n"].get<int>(), int(std::ceil(up["s"].get<double>() * 15 - 1e-9)));
  } else {
    std::printf("../shared/data/speech/jfk.wav not found: upload step skipped\n");
  }

  // 6. Record from the microphone (Chromium's fake device: a beep) and generate from it.
  br.eval("document.getElementById('record').click(); true");
  ASSERT_TRUE(br.wait_for("document.getElementById('record').classList.contains('recording')", 10)) << br.last_error();
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  br.eval("document.getElementById('record').click(); true");
  ASSERT_TRUE(br.wait_for("ha2g.state.phase === 'done' && ha2g.state.summary.audio_seconds > 1.5 && "
                          "ha2g.state.summary.audio_seconds < 10", 90))
      << br.eval("JSON.stringify({p: ha2g.state.phase, e: ha2g.state.error, s: ha2g.state.summary})");
  br.quit();
  EXPECT_EQ(srv.stop(SIGTERM), 0) << srv.log();
}

// Without three.js the page draws on a 2D canvas; with --token it asks for the token before anything else.
TEST(ServeBrowser, TokenPromptAndCanvasFallback) {
  const std::string chromium = find_chromium();
  if (chromium.empty()) GTEST_SKIP() << "Chromium not found (apt-get install chromium, or set HA2G_CHROMIUM): browser test skipped";
  const std::string dir = ha2g::test::temp_dir("serve_browser_token");
  ServerProcess srv;
  ASSERT_TRUE(srv.start(dir + "/tmp", {"--model", ha2g::test::source_dir() + "/models/ha2g_default.safetensors",
                                       "--token", "browser-secret", "--three-dir", dir + "/no-three-here"}))
      << srv.log();
  Browser br;
  std::string why;
  ASSERT_TRUE(br.start(chromium, dir + "/profile", &why)) << why;
  br.call("Page.enable");
  br.call("Page.navigate", {{"url", srv.base_url() + "/"}});
  ASSERT_TRUE(br.wait_for("window.ha2g && !document.getElementById('token-row').hidden", 30))
      << "the page must ask for the token: " << br.eval("document.getElementById('message').textContent");
  EXPECT_EQ(br.eval("ha2g.state.renderer"), "none");
  br.eval("const t = document.getElementById('token'); t.value = 'browser-secret';"
          " t.dispatchEvent(new Event('change')); true");
  ASSERT_TRUE(br.wait_for("ha2g.state.skeleton !== null && ha2g.state.renderer !== 'none'", 30)) << br.last_error();
  EXPECT_EQ(br.eval("ha2g.state.renderer"), "canvas2d");
  br.eval("document.getElementById('text').value = 'Hello there.'; document.getElementById('say').click(); true");
  ASSERT_TRUE(br.wait_for("ha2g.state.phase === 'done'", 90))
      << br.eval("JSON.stringify({p: ha2g.state.phase, e: ha2g.state.error})");
  br.eval("ha2g.seek(0); ha2g.play(); true");
  ASSERT_TRUE(br.wait_for("ha2g.state.currentFrame >= 2", 30)) << br.eval("JSON.stringify(ha2g.clock())");
  const json drawn = br.eval(
      "(() => { const c = document.querySelector('#view canvas'); const d = c.getContext('2d')"
      ".getImageData(0, 0, c.width, c.height).data; let n = 0;"
      " for (let i = 0; i < d.length; i += 4) if (d[i] + d[i+1] + d[i+2] > 250) n++; return n; })()");
  EXPECT_GT(drawn.get<int>(), 200) << "the 2D view must draw the skeleton";
  // The downloads carry the token too.
  const std::string downloads = dir + "/downloads";
  fs::create_directories(downloads);
  br.call("Browser.setDownloadBehavior", {{"behavior", "allow"}, {"downloadPath", downloads}}, false);
  br.eval("document.querySelector('#downloads [data-ext=npy]').click(); true");
  bool got = false;
  for (int i = 0; i < 200 && !got; ++i) {
    got = fs::exists(downloads + "/gestures.npy") && fs::file_size(downloads + "/gestures.npy") > 128;
    if (!got) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(got);
  EXPECT_EQ(slurp_file(downloads + "/gestures.npy").rfind("\x93NUMPY", 0), 0u);
  br.quit();
  EXPECT_EQ(srv.stop(SIGTERM), 0) << srv.log();
}
