#pragma once
// Where a kernel's last bit must not depend on the compiler's choices. GCC contracts a * b + c
// into one fused multiply-add wherever it can (-ffp-contract=fast, its default outside ISO
// mode), and whether it can at an inlined call depends on the code around it: an unrelated
// edit then changes a force's last bit, and a chaotic run's outcome with it. These two pin it.

#include <cmath>

namespace dem::contact {

/// a * b + c rounded once, where the machine has the instruction (one rounding is what GCC's
/// contraction gives); a * b + c as written where it has not.
inline double fused_multiply_add(double a, double b, double c) {
#ifdef __FP_FAST_FMA
  return std::fma(a, b, c);
#else
  return a * b + c;
#endif
}

/// x as rounded on its own: a product passed through it is not fused into the sum it enters.
inline double rounded(double x) {
#if defined(__has_builtin)
#if __has_builtin(__builtin_assoc_barrier)
  return __builtin_assoc_barrier(x);
#else
  return x;
#endif
#else
  return x;
#endif
}

} // namespace dem::contact
