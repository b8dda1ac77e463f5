// Helpers of the `ha2g serve` tests: start the real server binary on a free loopback port, talk to it
// over raw sockets, read its memory, make test audio. Header-only (included by test_serve*.cpp).
#pragma once
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "audio/wav.h"
#include "testing.h"

namespace ha2g::test {

// Speech-like test audio: a voiced tone with a syllable-rate envelope and noise.
inline std::vector<float> speechlike_audio(double seconds, int rate = 16000, uint32_t seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> nd(0.f, 0.03f);
  std::vector<float> x(size_t(seconds * rate));
  for (size_t i = 0; i < x.size(); ++i) {
    const double t = double(i) / rate;
    x[i] = float(0.3 * std::sin(2 * M_PI * 160 * t) * (0.5 + 0.5 * std::sin(2 * M_PI * 3.3 * t))) + nd(rng);
  }
  return x;
}

inline std::string write_test_wav(const std::string& path, double seconds, int rate = 16000, uint32_t seed = 1) {
  write_wav(path, speechlike_audio(seconds, rate, seed), rate);
  return path;
}

inline std::string slurp_file(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A running `ha2g serve`, stopped (SIGKILL) when destroyed unless stop() was called.
class ServerProcess {
 public:
  ServerProcess() = default;
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;
  ~ServerProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      int st;
      ::waitpid(pid_, &st, 0);
    }
  }

  // Starts `ha2g serve --port 0 --temp-dir <temp> ARGS` and waits (≤ timeout) for its "listening on" line.
  // Its stderr goes to <temp>/../server.log (printed by log() on failures).
  bool start(const std::string& temp, const std::vector<std::string>& args, double timeout_s = 120) {
    temp_ = temp;
    std::filesystem::create_directories(temp);
    log_path_ = temp + ".log";
    int out[2];
    if (::pipe(out) != 0) return false;
    std::vector<std::string> argv_s = {binary_dir() + "/ha2g", "serve", "--port", "0", "--temp-dir", temp};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(out[1], 1);
      int err = ::open(log_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (err >= 0) ::dup2(err, 2);
      ::close(out[0]);
      std::vector<char*> argv;
      for (auto& a : argv_s) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    ::close(out[1]);
    out_fd_ = out[0];
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    std::string buf;
    while (std::chrono::steady_clock::now() < deadline) {
      pollfd p{out_fd_, POLLIN, 0};
      if (::poll(&p, 1, 200) > 0) {
        char b[512];
        ssize_t n = ::read(out_fd_, b, sizeof b);
        if (n <= 0) break;
        buf.append(b, size_t(n));
        const auto at = buf.find("listening on http://");
        if (at != std::string::npos && buf.find('\n', at) != std::string::npos) {
          const auto colon = buf.find(':', at + 20);
          port_ = std::atoi(buf.c_str() + colon + 1);
          stdout_ = buf;
          return port_ > 0;
        }
      }
      int st;
      if (::waitpid(pid_, &st, WNOHANG) == pid_) {
        pid_ = -1;
        break;
      }
    }
    stdout_ = buf;
    return false;
  }

  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  std::string host() const { return "127.0.0.1"; }
  std::string base_url() const { return "http://127.0.0.1:" + std::to_string(port_); }
  std::string log() const { return slurp_file(log_path_) + stdout_; }

  // Sends `sig`, waits ≤ timeout for the exit; the exit status (128+signal if killed, -1 on timeout).
  int stop(int sig = SIGTERM, double timeout_s = 60) {
    if (pid_ <= 0) return -1;
    ::kill(pid_, sig);
    return wait_exit(timeout_s);
  }
  int wait_exit(double timeout_s) {
    if (pid_ <= 0) return -1;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    int st = 0;
    while (std::chrono::steady_clock::now() < deadline) {
      if (::waitpid(pid_, &st, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return -1;
  }

  // Resident memory of the server process (bytes), from /proc.
  uint64_t rss_bytes() const {
    std::ifstream f("/proc/" + std::to_string(pid_) + "/statm");
    uint64_t size = 0, rss = 0;
    f >> size >> rss;
    return rss * uint64_t(::sysconf(_SC_PAGESIZE));
  }

 private:
  pid_t pid_ = -1;
  int out_fd_ = -1, port_ = -1;
  std::string temp_, log_path_, stdout_;
};

// A raw TCP connection to the server (for what an HTTP client library will not do: stall, truncate, vanish).
class RawConnection {
 public:
  explicit RawConnection(int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(uint16_t(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      ::close(fd_);
      fd_ = -1;
    }
  }
  ~RawConnection() { close(); }
  bool ok() const { return fd_ >= 0; }
  bool send(const std::string& s) {
    size_t off = 0;
    while (off < s.size()) {
      ssize_t n = ::send(fd_, s.data() + off, s.size() - off, MSG_NOSIGNAL);
      if (n <= 0) return false;
      off += size_t(n);
    }
    return true;
  }
  // Reads until the peer closes, `until` appears, or the timeout passes.
  std::string read(double timeout_s, const std::string& until = "") {
    std::string got;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      char b[4096];
      ssize_t n = ::recv(fd_, b, sizeof b, 0);
      if (n <= 0) {
        closed_ = true;
        break;
      }
      got.append(b, size_t(n));
      if (!until.empty() && got.find(until) != std::string::npos) break;
    }
    return got;
  }
  bool peer_closed() const { return closed_; }
  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

 private:
  int fd_ = -1;
  bool closed_ = false;
};

// "HTTP/1.1 413 Payload Too Large\r\n..." → 413 (0 when not a response).
inline int status_of(const std::string& response) {
  if (response.rfind("HTTP/1.", 0) != 0 || response.size() < 12) return 0;
  return std::atoi(response.c_str() + 9);
}

}  // namespace ha2g::test
