// libFuzzer target: checkpoint files (decode, then eval's and verify's use of them); see fuzz_inputs.h
#include "fuzz_inputs.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  superl::fuzz::checkpoint_input(data, size);
  return 0;
}
