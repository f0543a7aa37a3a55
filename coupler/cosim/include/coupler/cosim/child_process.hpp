#pragma once
/// Participant processes started by cosim: fork/exec with the participant's output in a log
/// file, its own process group (so a terminal's Ctrl-C reaches cosim only, and cosim decides),
/// and PR_SET_PDEATHSIG so it dies with cosim even when cosim is killed with SIGKILL.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <sys/types.h>
#include <vector>

namespace coupler::cosim {

/// How a child process ended.
struct ExitStatus {
  bool exited = false; ///< true: normal exit with `code`; false: killed by `signal`
  int code = 0;
  int signal = 0;

  static ExitStatus from_wait_status(int status);
  bool success() const { return exited && code == 0; }
  /// "exited with status 3" or "was killed by signal 9 (SIGKILL)".
  std::string describe() const;
};

/// "SIGKILL" for 9, "signal 64" for what has no name.
std::string signal_name(int signal);

/// The folder holding the running executable (/proc/self/exe).
std::filesystem::path self_exe_dir();

/// Where a participant program is: a bare name is looked for in `self_dir` and then in PATH;
/// a name with '/' is relative to `case_dir` (or absolute). Throws std::runtime_error naming
/// the program and the places searched when there is no such executable file.
std::filesystem::path resolve_program(const std::string& program,
                                      const std::filesystem::path& case_dir,
                                      const std::filesystem::path& self_dir);

class ChildProcess {
public:
  /// Starts `program args...`. stdout and stderr go to `log_file` (truncated) or, when it is
  /// empty, to cosim's own. stdin is /dev/null. Throws std::runtime_error (with errno's text)
  /// when fork or exec fails; an exec failure is reported here, not as an exit status later.
  ChildProcess(std::string name, const std::filesystem::path& program,
               const std::vector<std::string>& args, const std::filesystem::path& log_file);
  ~ChildProcess(); ///< kills and reaps a child still running
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  const std::string& name() const { return name_; }
  pid_t pid() const { return pid_; }
  const std::filesystem::path& program() const { return program_; }
  const std::filesystem::path& log_file() const { return log_file_; }
  /// "participant 'fluid' (pid 123, fake_fluid)".
  std::string label() const;

  /// Reaps without blocking; the exit status once the child has ended (kept afterwards).
  std::optional<ExitStatus> poll();
  /// Waits up to `seconds` for the child to end.
  std::optional<ExitStatus> wait_for(double seconds);
  /// Waits `grace` s for a voluntary exit, then SIGTERM to the process group, then after
  /// another `grace` s SIGKILL; always reaps. Returns how it ended.
  ExitStatus stop(double grace);
  /// Sends `signal` to the child's process group (nothing once it has been reaped).
  void send_signal(int signal);
  /// Peak resident memory, KiB, once reaped (wait4's ru_maxrss: the largest of the child and
  /// the descendants it reaped, so under mpirun the largest rank); empty before.
  std::optional<long> peak_rss_kib() const { return peak_rss_kib_; }
  /// The last `n` lines of the log file (empty without one).
  std::vector<std::string> log_tail(std::size_t n) const;
  /// The log's lines completed since the last call (none without a log file), read from where
  /// the last call stopped, at most `max_bytes` a call: cosim relays a participant's warnings
  /// while it runs. A line not yet ended by a newline comes with a later call.
  std::vector<std::string> new_log_lines(std::size_t max_bytes = 1u << 20);

private:
  std::string name_;
  std::filesystem::path program_, log_file_;
  pid_t pid_ = -1;
  std::optional<ExitStatus> status_;
  std::optional<long> peak_rss_kib_;
  std::uintmax_t log_read_ = 0; ///< bytes of the log new_log_lines() has read
  std::string log_partial_;     ///< the unfinished last line it has read
};

} // namespace coupler::cosim
