#pragma once
/// SIGINT / SIGTERM turned into something the poll loop reads: the handler only writes the
/// signal number into a non-blocking pipe (async-signal-safe); cosim does the work. SIGUSR1
/// asks for a checkpoint at the next window (a flag, not a stop).

namespace coupler::cosim {

class SignalPipe {
public:
  /// Installs the handlers (one SignalPipe per process); the destructor restores the old ones.
  SignalPipe();
  ~SignalPipe();
  SignalPipe(const SignalPipe&) = delete;
  SignalPipe& operator=(const SignalPipe&) = delete;

  /// The first signal received and not yet taken, or 0.
  int take();
  /// True once after each SIGUSR1 (a checkpoint asked for).
  bool take_checkpoint_request();
  /// The signal received first since construction (0 if none), kept after take().
  int first() const { return first_; }

private:
  int first_ = 0;
};

} // namespace coupler::cosim
