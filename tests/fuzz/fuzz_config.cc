// libFuzzer target: run config TOML files (load, write back, read back); see fuzz_inputs.h
#include "fuzz_inputs.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  superl::fuzz::config_input(data, size);
  return 0;
}
