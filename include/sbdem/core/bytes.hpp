// Byte buffers for messages and hashing: a trivially copyable value appended to a buffer and
// read back from a cursor (memcpy, so no alignment is assumed).
#pragma once
#include <cstring>
#include <type_traits>
#include <vector>

namespace sbdem {

using Bytes = std::vector<unsigned char>;

template <class T>
void put(Bytes& b, const T& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  const auto* p = reinterpret_cast<const unsigned char*>(&v);
  b.insert(b.end(), p, p + sizeof(T));
}

template <class T>
T get(const unsigned char*& p) {
  static_assert(std::is_trivially_copyable_v<T>);
  T v;
  std::memcpy(&v, p, sizeof(T));
  p += sizeof(T);
  return v;
}

}  // namespace sbdem
