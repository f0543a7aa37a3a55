#pragma once
// A child process for the protocol tests: started with posix_spawn, killed and reaped on
// destruction, so a failing test never leaves a stopped peer behind.
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace scp_test {

class ChildProcess {
public:
  /// Runs argv[0] (a path) with the environment plus `extra_env` ("KEY=VALUE").
  explicit ChildProcess(std::vector<std::string> argv, std::vector<std::string> extra_env = {}) {
    std::vector<std::string> env;
    for (char** e = environ; *e; ++e) {
      env.emplace_back(*e);
    }
    for (auto& x : extra_env) {
      env.push_back(x);
    }
    std::vector<char*> a, e;
    for (auto& s : argv) {
      a.push_back(s.data());
    }
    a.push_back(nullptr);
    for (auto& s : env) {
      e.push_back(s.data());
    }
    e.push_back(nullptr);
    if (posix_spawn(&pid_, a[0], nullptr, nullptr, a.data(), e.data()) != 0) {
      throw std::runtime_error("cannot start " + argv[0]);
    }
  }
  ~ChildProcess() {
    if (!status_) {
      ::kill(pid_, SIGKILL);
      int s;
      ::waitpid(pid_, &s, 0);
    }
  }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  void kill(int sig) { ::kill(pid_, sig); }

  /// The raw wait status once the child has ended, or nothing after `timeout`.
  std::optional<int> wait_for(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (!status_) {
      int s;
      if (::waitpid(pid_, &s, WNOHANG) == pid_) {
        status_ = s;
      } else if (std::chrono::steady_clock::now() > deadline) {
        break;
      } else {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    }
    return status_;
  }
  /// True when the child is stopped (SIGSTOP), by /proc state.
  bool is_stopped() const {
    std::string path = "/proc/" + std::to_string(pid_) + "/stat";
    FILE* f = std::fopen(path.c_str(), "r");
    if (!f) {
      return false;
    }
    char buf[512] = {};
    std::fread(buf, 1, sizeof buf - 1, f);
    std::fclose(f);
    std::string s(buf);
    auto close = s.rfind(')');
    return close != std::string::npos && close + 2 < s.size() && s[close + 2] == 'T';
  }

private:
  pid_t pid_ = -1;
  std::optional<int> status_;
};

inline std::string python() {
  return SANDCOSIM_PYTHON;
}
inline std::string source(const std::string& rel) {
  return std::string(SANDCOSIM_SOURCE_DIR) + "/" + rel;
}
inline std::string binary(const std::string& name) {
  return std::string(SANDCOSIM_BINARY_DIR) + "/bin/" + name;
}
inline std::string python_env() {
  return "PYTHONPATH=" + source("coupler/python") + ":" + source("tests/protocol");
}
/// A fresh ipc endpoint under /tmp (short enough for a unix socket).
inline std::string fresh_ipc(const std::string& tag) {
  static int n = 0;
  return "ipc:///tmp/scp-test-" + std::to_string(::getpid()) + "-" + tag + "-" +
         std::to_string(n++) + ".ipc";
}

} // namespace scp_test
