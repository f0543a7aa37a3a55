#include "coupler/cosim/child_process.hpp"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <deque>
#include <fcntl.h>
#include <fstream>
#include <stdexcept>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

namespace coupler::cosim {

namespace fs = std::filesystem;

ExitStatus ExitStatus::from_wait_status(int status) {
  ExitStatus s;
  if (WIFEXITED(status)) {
    s.exited = true;
    s.code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    s.signal = WTERMSIG(status);
  }
  return s;
}

std::string signal_name(int signal) {
  // sigabbrev_np is glibc >= 2.32 only; the few signals a participant dies of are enough.
  switch (signal) {
  case SIGHUP:
    return "SIGHUP";
  case SIGINT:
    return "SIGINT";
  case SIGQUIT:
    return "SIGQUIT";
  case SIGILL:
    return "SIGILL";
  case SIGTRAP:
    return "SIGTRAP";
  case SIGABRT:
    return "SIGABRT";
  case SIGBUS:
    return "SIGBUS";
  case SIGFPE:
    return "SIGFPE";
  case SIGKILL:
    return "SIGKILL";
  case SIGUSR1:
    return "SIGUSR1";
  case SIGSEGV:
    return "SIGSEGV";
  case SIGUSR2:
    return "SIGUSR2";
  case SIGPIPE:
    return "SIGPIPE";
  case SIGALRM:
    return "SIGALRM";
  case SIGTERM:
    return "SIGTERM";
  case SIGSTOP:
    return "SIGSTOP";
  case SIGXCPU:
    return "SIGXCPU";
  default:
    return "signal " + std::to_string(signal);
  }
}

std::string ExitStatus::describe() const {
  if (exited) {
    return "exited with status " + std::to_string(code);
  }
  return "was killed by signal " + std::to_string(signal) + " (" + signal_name(signal) + ")";
}

fs::path self_exe_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::current_path() : exe.parent_path();
}

namespace {

bool is_executable_file(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec) && ::access(p.c_str(), X_OK) == 0;
}

} // namespace

fs::path resolve_program(const std::string& program, const fs::path& case_dir,
                         const fs::path& self_dir) {
  if (program.empty()) {
    throw std::runtime_error("empty program name");
  }
  if (program.find('/') != std::string::npos) {
    fs::path p = program;
    if (p.is_relative()) {
      p = case_dir / p;
    }
    p = p.lexically_normal();
    if (!is_executable_file(p)) {
      throw std::runtime_error("program '" + program + "': " + p.string() +
                               " is not an executable file (a path with '/' is relative to the "
                               "case folder " +
                               case_dir.string() + ")");
    }
    return p;
  }
  std::vector<fs::path> searched{self_dir};
  if (const char* path = std::getenv("PATH")) {
    std::string s = path;
    std::size_t start = 0;
    while (start <= s.size()) {
      const std::size_t end = std::min(s.find(':', start), s.size());
      if (end > start) {
        searched.emplace_back(s.substr(start, end - start));
      }
      start = end + 1;
    }
  }
  for (const auto& dir : searched) {
    if (is_executable_file(dir / program)) {
      return dir / program;
    }
  }
  std::string where = self_dir.string() + " (beside cosim) and PATH";
  throw std::runtime_error("program '" + program + "' not found in " + where);
}

ChildProcess::ChildProcess(std::string name, const fs::path& program,
                           const std::vector<std::string>& args, const fs::path& log_file)
    : name_(std::move(name)), program_(program), log_file_(log_file) {
  std::vector<std::string> argv_s{program.string()};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  argv.reserve(argv_s.size() + 1);
  for (auto& a : argv_s) {
    argv.push_back(a.data());
  }
  argv.push_back(nullptr);

  // Everything the child needs is prepared before fork: after it only async-signal-safe calls.
  int log_fd = -1;
  if (!log_file.empty()) {
    log_fd = ::open(log_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (log_fd < 0) {
      throw std::runtime_error("cannot open log file " + log_file.string() + ": " +
                               std::strerror(errno));
    }
  }
  const int null_fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  // The child reports an exec failure through this pipe; a successful exec closes it.
  int report[2];
  if (::pipe2(report, O_CLOEXEC) != 0) {
    throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  }
  const pid_t parent = ::getpid();

  const pid_t pid = ::fork();
  if (pid < 0) {
    const int err = errno;
    ::close(report[0]);
    ::close(report[1]);
    if (log_fd >= 0) {
      ::close(log_fd);
    }
    if (null_fd >= 0) {
      ::close(null_fd);
    }
    throw std::runtime_error("cannot start " + label() + ": fork: " + std::strerror(err));
  }
  if (pid == 0) {
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) { // cosim died before prctl took effect
      ::_exit(127);
    }
    sigset_t none;
    sigemptyset(&none);
    ::sigprocmask(SIG_SETMASK, &none, nullptr);
    if (null_fd >= 0) {
      ::dup2(null_fd, 0);
    }
    if (log_fd >= 0) {
      ::dup2(log_fd, 1);
      ::dup2(log_fd, 2);
    }
    ::execv(argv[0], argv.data());
    const int err = errno;
    [[maybe_unused]] auto n = ::write(report[1], &err, sizeof err);
    ::_exit(127);
  }
  pid_ = pid;
  ::setpgid(pid, pid); // also here, so the group exists before we might signal it
  ::close(report[1]);
  if (log_fd >= 0) {
    ::close(log_fd);
  }
  if (null_fd >= 0) {
    ::close(null_fd);
  }
  int err = 0;
  ssize_t n;
  do {
    n = ::read(report[0], &err, sizeof err);
  } while (n < 0 && errno == EINTR);
  ::close(report[0]);
  if (n == static_cast<ssize_t>(sizeof err)) {
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    throw std::runtime_error("cannot start participant '" + name_ + "': " + program.string() +
                             ": " + std::strerror(err));
  }
}

ChildProcess::~ChildProcess() {
  if (pid_ > 0 && !status_) {
    ::kill(-pid_, SIGKILL);
    ::kill(pid_, SIGKILL);
    int status = 0;
    while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
  }
}

std::string ChildProcess::label() const {
  return "participant '" + name_ + "' (pid " + std::to_string(pid_) + ", " +
         program_.filename().string() + ")";
}

std::optional<ExitStatus> ChildProcess::poll() {
  if (status_ || pid_ <= 0) {
    return status_;
  }
  int status = 0;
  struct rusage usage {};
  const pid_t r = ::wait4(pid_, &status, WNOHANG, &usage);
  if (r == pid_) {
    status_ = ExitStatus::from_wait_status(status);
    peak_rss_kib_ = usage.ru_maxrss;
  }
  return status_;
}

std::optional<ExitStatus> ChildProcess::wait_for(double seconds) {
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(std::max(0.0, seconds));
  while (true) {
    if (auto s = poll()) {
      return s;
    }
    if (std::chrono::steady_clock::now() >= deadline) {
      return std::nullopt;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

ExitStatus ChildProcess::stop(double grace) {
  if (auto s = wait_for(grace)) {
    return *s;
  }
  ::kill(-pid_, SIGTERM);
  ::kill(-pid_, SIGCONT); // a stopped (hung) child acts on SIGTERM only once continued
  if (auto s = wait_for(grace)) {
    return *s;
  }
  ::kill(-pid_, SIGKILL);
  ::kill(pid_, SIGKILL);
  int status = 0;
  struct rusage usage {};
  while (::wait4(pid_, &status, 0, &usage) < 0 && errno == EINTR) {
  }
  status_ = ExitStatus::from_wait_status(status);
  peak_rss_kib_ = usage.ru_maxrss;
  return *status_;
}

void ChildProcess::send_signal(int signal) {
  if (pid_ > 0 && !poll()) {
    ::kill(-pid_, signal);
  }
}

std::vector<std::string> ChildProcess::log_tail(std::size_t n) const {
  std::vector<std::string> out;
  if (log_file_.empty() || n == 0) {
    return out;
  }
  std::ifstream in(log_file_);
  std::deque<std::string> lines;
  std::string line;
  while (std::getline(in, line)) {
    lines.push_back(line);
    if (lines.size() > n) {
      lines.pop_front();
    }
  }
  out.assign(lines.begin(), lines.end());
  return out;
}

std::vector<std::string> ChildProcess::new_log_lines(std::size_t max_bytes) {
  std::vector<std::string> out;
  if (log_file_.empty() || max_bytes == 0) {
    return out;
  }
  std::ifstream in(log_file_, std::ios::binary);
  if (!in || !in.seekg(static_cast<std::streamoff>(log_read_))) {
    return out;
  }
  std::string chunk(max_bytes, '\0');
  in.read(chunk.data(), static_cast<std::streamsize>(max_bytes));
  chunk.resize(static_cast<std::size_t>(in.gcount()));
  log_read_ += chunk.size();
  std::size_t from = 0;
  for (std::size_t nl; (nl = chunk.find('\n', from)) != std::string::npos; from = nl + 1) {
    out.push_back(log_partial_ + chunk.substr(from, nl - from));
    log_partial_.clear();
  }
  // Kept for the next call, bounded: a line that never ends does not grow cosim's memory.
  log_partial_ += chunk.substr(from, max_bytes - std::min(max_bytes, log_partial_.size()));
  return out;
}

} // namespace coupler::cosim
