// The libFuzzer entry point of every fuzz_<name> executable: it calls the harness
// named by PENUMBRA_FUZZ_HARNESS (set by penumbra_fuzz_target in CMakeLists.txt).
#include "harness.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return penumbra::fuzz::PENUMBRA_FUZZ_HARNESS(data, size);
}
