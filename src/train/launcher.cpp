// Single-machine launcher for data-parallel training (see launcher.h).
#include "train/launcher.h"

#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "common/error.h"

extern char** environ;

namespace ha2g::train {
namespace fs = std::filesystem;
namespace {

int free_port() {
  int s = ::socket(AF_INET, SOCK_STREAM, 0);
  require(s >= 0, "launcher", std::string("socket: ") + std::strerror(errno));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof a;
  const bool ok = ::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
                  ::getsockname(s, reinterpret_cast<sockaddr*>(&a), &len) == 0;
  ::close(s);
  require(ok, "launcher", "no free TCP port on 127.0.0.1");
  return ntohs(a.sin_port);
}

std::string signal_name(int sig) {
  const char* d = ::sigabbrev_np(sig);
  return d ? std::string("SIG") + d : "signal " + std::to_string(sig);
}

// The worker's own message from its TORCHELASTIC_ERROR_FILE ("" when it left none).
std::string worker_message(const std::string& path) {
  std::ifstream f(path);
  if (!f) return "";
  std::stringstream ss;
  ss << f.rdbuf();
  try {
    auto j = nlohmann::json::parse(ss.str());
    const auto& m = j.at("message");
    return m.is_string() ? m.get<std::string>() : m.at("message").get<std::string>();
  } catch (...) {
    return "";
  }
}

struct Worker {
  pid_t pid = -1;
  int rank = 0;
  bool running = false;
  int status = 0;
  bool stopped_by_us = false;
  std::string error_file;
};

}  // namespace

std::vector<std::string> worker_args(const std::vector<std::string>& args) {
  std::vector<std::string> out;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--nproc-per-node" || a == "--master-port") {
      ++i;  // and its value
      continue;
    }
    if (a.rfind("--nproc-per-node=", 0) == 0 || a.rfind("--master-port=", 0) == 0) continue;
    out.push_back(a);
  }
  return out;
}

int launch_local(const LaunchOptions& o) {
  require(o.nproc >= 1 && o.nproc <= 1024, "--nproc-per-node", "must be in 1..1024");
  require(o.master_port >= 0 && o.master_port <= 65535, "--master-port", "must be in 0..65535");
  // The store lives here, so it outlives any worker and no rank has to win a race for the port.
  c10d::TCPStoreOptions so;
  so.port = uint16_t(o.master_port ? o.master_port : free_port());
  so.isServer = true;
  so.numWorkers = o.nproc;
  so.waitWorkers = false;
  so.timeout = std::chrono::seconds(o.timeout_s);
  c10::intrusive_ptr<c10d::TCPStore> store;
  try {
    store = c10::make_intrusive<c10d::TCPStore>("127.0.0.1", so);
  } catch (const std::exception& e) {
    std::string m = e.what();
    fail("launcher", "cannot host the rendezvous store on 127.0.0.1:" + std::to_string(so.port) +
                         " (port in use?): " + m.substr(0, m.find('\n')));
  }
  const int port = store->getPort();

  char tmpl[] = "/tmp/ha2g-launch-XXXXXX";
  require(::mkdtemp(tmpl) != nullptr, "launcher", std::string("mkdtemp: ") + std::strerror(errno));
  const std::string tmp = tmpl;
  struct Cleanup {
    std::string dir;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(dir, ec);
    }
  } cleanup{tmp};

  char self[4096];
  const ssize_t n = ::readlink("/proc/self/exe", self, sizeof self - 1);
  require(n > 0, "launcher", "cannot find this program (/proc/self/exe)");
  self[n] = '\0';

  // Signals arrive through sigtimedwait below; workers get the default mask back before exec.
  sigset_t set, old;
  sigemptyset(&set);
  for (int s : {SIGINT, SIGTERM, SIGHUP, SIGCHLD}) sigaddset(&set, s);
  pthread_sigmask(SIG_BLOCK, &set, &old);

  std::vector<Worker> workers(size_t(o.nproc));
  const pid_t launcher = ::getpid();
  for (int r = 0; r < o.nproc; ++r) {
    Worker& w = workers[size_t(r)];
    w.rank = r;
    w.error_file = tmp + "/rank" + std::to_string(r) + ".json";
    // Everything the child needs is built before fork: only async-signal-safe calls happen after it.
    std::vector<std::string> env_s;
    for (char** e = environ; *e; ++e) {
      std::string kv = *e;
      const std::string k = kv.substr(0, kv.find('='));
      if (k == "RANK" || k == "WORLD_SIZE" || k == "LOCAL_RANK" || k == "LOCAL_WORLD_SIZE" || k == "MASTER_ADDR" ||
          k == "MASTER_PORT" || k == "HA2G_LAUNCHER_STORE" || k == "TORCHELASTIC_ERROR_FILE")
        continue;
      env_s.push_back(kv);
    }
    env_s.push_back("RANK=" + std::to_string(r));
    env_s.push_back("LOCAL_RANK=" + std::to_string(r));
    env_s.push_back("WORLD_SIZE=" + std::to_string(o.nproc));
    env_s.push_back("LOCAL_WORLD_SIZE=" + std::to_string(o.nproc));
    env_s.push_back("MASTER_ADDR=127.0.0.1");
    env_s.push_back("MASTER_PORT=" + std::to_string(port));
    env_s.push_back("HA2G_LAUNCHER_STORE=1");
    env_s.push_back("TORCHELASTIC_ERROR_FILE=" + w.error_file);
    std::vector<char*> envp, argv;
    for (auto& s : env_s) envp.push_back(s.data());
    envp.push_back(nullptr);
    std::vector<std::string> args = o.args;
    args.insert(args.begin(), self);
    for (auto& s : args) argv.push_back(s.data());
    argv.push_back(nullptr);
    const pid_t pid = ::fork();
    if (pid < 0) {
      for (auto& x : workers)
        if (x.running) ::kill(x.pid, SIGKILL);
      fail("launcher", std::string("fork: ") + std::strerror(errno));
    }
    if (pid == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // a killed launcher takes its workers along
      if (::getppid() != launcher) ::_exit(127);
      pthread_sigmask(SIG_SETMASK, &old, nullptr);
      ::execve(self, argv.data(), envp.data());
      ::_exit(127);
    }
    w.pid = pid;
    w.running = true;
  }

  using Clock = std::chrono::steady_clock;
  int forwarded = 0;            // signal forwarded to the workers (0 = none)
  int first_failed = -1;        // rank of the first failure seen
  Clock::time_point stop_at{}, kill_at{};
  bool stopping = false;
  auto live = [&] {
    int k = 0;
    for (auto& w : workers) k += w.running;
    return k;
  };
  while (live() > 0) {
    // Reap.
    for (;;) {
      int st = 0;
      const pid_t p = ::waitpid(-1, &st, WNOHANG);
      if (p <= 0) break;
      for (auto& w : workers)
        if (w.running && w.pid == p) {
          w.running = false;
          w.status = st;
          const bool ok = WIFEXITED(st) && WEXITSTATUS(st) == 0;
          if (!ok && first_failed < 0 && !w.stopped_by_us) {
            first_failed = w.rank;
            // Give the others a moment to fail on their own (they usually see the dead peer), then stop them.
            stop_at = Clock::now() + std::chrono::seconds(2);
          }
        }
    }
    if (live() == 0) break;
    const auto now = Clock::now();
    if ((first_failed >= 0 || forwarded) && !stopping && now >= stop_at) {
      stopping = true;
      for (auto& w : workers)
        if (w.running) {
          w.stopped_by_us = true;
          ::kill(w.pid, SIGTERM);
        }
      kill_at = now + std::chrono::seconds(o.grace_s);
    }
    if (stopping && now >= kill_at)
      for (auto& w : workers)
        if (w.running) ::kill(w.pid, SIGKILL);
    timespec ts{0, 100 * 1000 * 1000};
    siginfo_t info;
    const int sig = ::sigtimedwait(&set, &info, &ts);
    if (sig == SIGINT || sig == SIGTERM || sig == SIGHUP) {
      forwarded = sig;
      for (auto& w : workers)
        if (w.running) ::kill(w.pid, sig);
      if (!stopping) stop_at = Clock::now() + std::chrono::seconds(o.grace_s);
    }
  }
  pthread_sigmask(SIG_SETMASK, &old, nullptr);

  if (first_failed < 0 && !forwarded) return 0;
  if (forwarded) fail("launcher", "interrupted by " + signal_name(forwarded) + "; the workers were stopped");
  // The root cause: a worker that died by a signal nobody sent it, else the first that failed.
  const Worker* root = first_failed >= 0 ? &workers[size_t(first_failed)] : nullptr;
  for (const auto& w : workers)
    if (!w.stopped_by_us && WIFSIGNALED(w.status)) {
      root = &w;
      break;
    }
  std::string how = WIFSIGNALED(root->status) ? "was killed by " + signal_name(WTERMSIG(root->status))
                                              : "exited with status " + std::to_string(WEXITSTATUS(root->status));
  std::string msg = worker_message(root->error_file);
  fail("rank " + std::to_string(root->rank) + " of " + std::to_string(o.nproc),
       how + (msg.empty() ? "" : ": " + msg) + " (the other workers were stopped)");
}

}  // namespace ha2g::train
