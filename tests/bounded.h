// Runs a piece of a test in a forked child with a memory and time bound, so a regression that would crash,
// hang or take all memory (the hostile-input findings) fails the test instead of taking the runner down.
#pragma once
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <functional>
#include <string>

#include "common/error.h"

namespace ha2g::test {

// Virtual memory of this process now (bytes), from /proc/self/statm.
inline uint64_t current_vm_bytes() {
  std::ifstream f("/proc/self/statm");
  uint64_t pages = 0;
  f >> pages;
  return pages * uint64_t(::sysconf(_SC_PAGESIZE));
}

// Outcome of `f` in the child: "error: <what>" for a ha2g::Error, "ok" when it returned, "exception: <what>"
// for any other exception (std::bad_alloc, c10::Error...), "signal <n>" when it crashed, "timeout" when it
// ran past `seconds`. `extra_bytes`: address space allowed beyond what the process has now (ignored under
// AddressSanitizer, which reserves terabytes of shadow memory).
inline std::string run_bounded(const std::function<void()>& f, uint64_t extra_bytes = uint64_t(1) << 30, int seconds = 60) {
  int fds[2];
  if (::pipe(fds) != 0) return "pipe failed";
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
#ifndef HA2G_SANITIZED
    struct rlimit rl;
    rl.rlim_cur = rl.rlim_max = rlim_t(current_vm_bytes() + extra_bytes);
    ::setrlimit(RLIMIT_AS, &rl);
#endif
    ::alarm(unsigned(seconds));
    std::string out;
    try {
      f();
      out = "ok";
    } catch (const Error& e) {
      out = std::string("error: ") + e.what();
    } catch (const std::exception& e) {
      out = std::string("exception: ") + e.what();
    } catch (...) {
      out = "exception: unknown";
    }
    if (::write(fds[1], out.data(), out.size()) < 0) _exit(3);
    _exit(0);
  }
  ::close(fds[1]);
  std::string out;
  char buf[4096];
  ssize_t n;
  while ((n = ::read(fds[0], buf, sizeof buf)) > 0) out.append(buf, size_t(n));
  ::close(fds[0]);
  int st = 0;
  ::waitpid(pid, &st, 0);
  if (WIFSIGNALED(st)) return WTERMSIG(st) == SIGALRM ? "timeout" : "signal " + std::to_string(WTERMSIG(st));
  return out.empty() ? "no result (exit " + std::to_string(WEXITSTATUS(st)) + ")" : out;
}

inline bool starts_with(const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; }

}  // namespace ha2g::test
