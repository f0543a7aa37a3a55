#pragma once
// Shared by the fuzz targets: what counts as a finding. A target may refuse its input with the
// error type its reader documents; anything else (another exception, a failed property, and
// whatever ASan / UBSan catch) aborts, which libFuzzer records as a crash with its input.

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

namespace fuzz {

[[noreturn]] inline void finding(const std::string& what) {
  std::fprintf(stderr, "fuzz finding: %s\n", what.c_str());
  std::abort();
}

// Runs `body`; `Refusal` is the documented way to refuse an input.
template <class Refusal, class F> void expect_refusal_only(const char* reader, F&& body) {
  try {
    body();
  } catch (const Refusal&) {
  } catch (const std::exception& e) {
    finding(std::string(reader) + " threw an undocumented exception: " + e.what());
  } catch (...) {
    finding(std::string(reader) + " threw something that is not a std::exception");
  }
}

} // namespace fuzz
