// The built-in launcher of `ha2g train --nproc-per-node N` (and train-ae): N worker processes on this
// machine with the environment torchrun would give them, over a TCPStore the launcher hosts on loopback;
// signals are forwarded, and the first worker that fails takes the job down with its own message.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace ha2g::train {

struct LaunchOptions {
  int nproc = 1;
  int master_port = 0;                 // 0 = a free port
  std::vector<std::string> args;       // the workers' arguments after the program name
  int64_t grace_s = 10;                // SIGTERM → SIGKILL delay when taking the other workers down
  int64_t timeout_s = 600;             // the store's timeout (as --dist-timeout)
};

// Runs the job and returns when every worker has exited: 0 when all succeeded. Error (one line: the failing
// rank, how it ended and its own error message) when one failed; the others are stopped first. A SIGINT,
// SIGTERM or SIGHUP sent to the launcher goes to every worker, and the job ends with an error.
int launch_local(const LaunchOptions& o);

// The arguments with "--nproc-per-node N" / "--nproc-per-node=N" (and the launcher's --master-port) removed.
std::vector<std::string> worker_args(const std::vector<std::string>& args);

}  // namespace ha2g::train
