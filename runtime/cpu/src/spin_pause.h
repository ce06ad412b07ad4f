// spin_pause.h — the CPU's spin-wait hint for the thread pool's waiting loops, one line per
// architecture: x86 PAUSE, aarch64 YIELD, nothing elsewhere. Header-only, no state, cannot fail.
#pragma once

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace vilrt::cpu {

inline void spin_pause() {
#if defined(__x86_64__) || defined(__i386__)
  _mm_pause();
#elif defined(__aarch64__)
  asm volatile("yield" ::: "memory");
#endif
}

}  // namespace vilrt::cpu
