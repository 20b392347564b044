// The run-time choice of pack width (see lanes.hpp).
#include "sbdem/core/lanes.hpp"

#include <stdexcept>
#include <string>

namespace sbdem {

namespace {

bool cpu_has(SimdLevel level) {
  switch (level) {
    case SimdLevel::avx512:
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
             __builtin_cpu_supports("avx512vl");
    case SimdLevel::avx2:
      return __builtin_cpu_supports("avx2");
    case SimdLevel::sse2:
      return true;
  }
  return false;
}

SimdLevel& current_level() {
  static SimdLevel level = best_simd_level();
  return level;
}

}  // namespace

SimdLevel best_simd_level() {
  for (SimdLevel l : {SimdLevel::avx512, SimdLevel::avx2})
    if (cpu_has(l)) return l;
  return SimdLevel::sse2;
}

SimdLevel simd_level() {
  return current_level();
}

void set_simd_level(SimdLevel level) {
  if (!cpu_has(level))
    throw std::invalid_argument(std::string("this CPU has no ") + simd_name(level) +
                                " instructions");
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
  }
  return "?";
}

}  // namespace sbdem
