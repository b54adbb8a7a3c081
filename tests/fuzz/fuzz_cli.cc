// libFuzzer target: the command line (parse and resolve the train config); see fuzz_inputs.h
#include "fuzz_inputs.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  superl::fuzz::cli_input(data, size);
  return 0;
}
