// The run-time choice of pack width (see lanes.hpp): the widest the CPU has, asked once. A
// portable build (pack.hpp) has one level, generic, whatever the CPU.
#include "sbdem/core/lanes.hpp"

#include <stdexcept>
#include <string>

namespace sbdem {

namespace {

bool cpu_has(SimdLevel level) {
#if !SBDEM_LANES_X86
  return level == SimdLevel::generic;
#else
  switch (level) {
    case SimdLevel::avx512:
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
             __builtin_cpu_supports("avx512vl");
    case SimdLevel::avx2:
      return __builtin_cpu_supports("avx2");
    case SimdLevel::sse2:
      return true;
    case SimdLevel::generic:
      return false;  // the portable lanes are a build of their own (SBDEM_SIMD=generic)
  }
  return false;
#endif
}

SimdLevel& current_level() {
  static SimdLevel level = best_simd_level();
  return level;
}

}  // namespace

SimdLevel best_simd_level() {
  if (!SBDEM_LANES_X86) return SimdLevel::generic;
  for (SimdLevel l : {SimdLevel::avx512, SimdLevel::avx2})
    if (cpu_has(l)) return l;
  return SimdLevel::sse2;
}

SimdLevel simd_level() {
  return current_level();
}

void set_simd_level(SimdLevel level) {
  if (!cpu_has(level) && !SBDEM_LANES_X86)
    throw std::invalid_argument(
        std::string("this build has the portable lanes only (generic): no ") + simd_name(level));
  if (!cpu_has(level))
    throw std::invalid_argument(
        level == SimdLevel::generic
            ? std::string("this build has the x86 lanes: configure with -DSBDEM_SIMD=generic")
            : std::string("this CPU has no ") + simd_name(level) + " instructions");
  current_level() = level;
}

const char* simd_name(SimdLevel level) {
  switch (level) {
    case SimdLevel::avx512:
      return "avx512";
    case SimdLevel::avx2:
      return "avx2";
    case SimdLevel::sse2:
      return "sse2";
    case SimdLevel::generic:
      return "generic";
  }
  return "?";
}

}  // namespace sbdem
