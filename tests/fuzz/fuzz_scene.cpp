// libFuzzer target for the scene-file reader: any byte string must either parse into a
// Scene (whose derived parameters are then computed) or be refused with an InputError.
// Any other exception, a crash, a hang or a sanitizer report is a bug.
// Built and run by tools/fuzz (clang -fsanitize=fuzzer,address,undefined).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <string>

#include "sbdem/io/scene_file.hpp"

namespace sbdem {
double derive_for_fuzz(const Scene& s);
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const sbdem::Scene s = sbdem::parse_scene(text, "<fuzz>");
    (void)sbdem::derive_for_fuzz(s);
  } catch (const sbdem::InputError&) {
    // refused cleanly
  } catch (const std::exception& e) {
    std::fprintf(stderr, "unexpected exception: %s\n", e.what());
    std::abort();
  }
  return 0;
}
