#include "coupler/cosim/signal_pipe.hpp"

#include <cerrno>
#include <csignal>
#include <fcntl.h>
#include <stdexcept>
#include <unistd.h>

namespace coupler::cosim {

namespace {

int g_pipe[2] = {-1, -1};
struct sigaction g_old_int, g_old_term, g_old_usr1;
volatile std::sig_atomic_t g_checkpoint = 0;

extern "C" void on_checkpoint(int) {
  g_checkpoint = 1;
}

extern "C" void on_signal(int signo) {
  const int saved = errno;
  const unsigned char b = static_cast<unsigned char>(signo);
  [[maybe_unused]] auto n = ::write(g_pipe[1], &b, 1);
  errno = saved;
}

} // namespace

SignalPipe::SignalPipe() {
  if (g_pipe[0] >= 0) {
    throw std::logic_error("SignalPipe: only one per process");
  }
  if (::pipe2(g_pipe, O_NONBLOCK | O_CLOEXEC) != 0) {
    throw std::runtime_error("SignalPipe: pipe2 failed");
  }
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  ::sigaction(SIGINT, &sa, &g_old_int);
  ::sigaction(SIGTERM, &sa, &g_old_term);
  struct sigaction su {};
  su.sa_handler = on_checkpoint;
  sigemptyset(&su.sa_mask);
  su.sa_flags = SA_RESTART;
  ::sigaction(SIGUSR1, &su, &g_old_usr1);
}

bool SignalPipe::take_checkpoint_request() {
  if (g_checkpoint == 0) {
    return false;
  }
  g_checkpoint = 0;
  return true;
}

SignalPipe::~SignalPipe() {
  ::sigaction(SIGINT, &g_old_int, nullptr);
  ::sigaction(SIGTERM, &g_old_term, nullptr);
  ::sigaction(SIGUSR1, &g_old_usr1, nullptr);
  ::close(g_pipe[0]);
  ::close(g_pipe[1]);
  g_pipe[0] = g_pipe[1] = -1;
}

int SignalPipe::take() {
  unsigned char b = 0;
  int got = 0;
  while (::read(g_pipe[0], &b, 1) == 1) {
    if (got == 0) {
      got = b;
    }
  }
  if (got != 0 && first_ == 0) {
    first_ = got;
  }
  return got;
}

} // namespace coupler::cosim
