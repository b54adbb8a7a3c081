// one input of each fuzz target, shared by the libFuzzer binaries (tests/fuzz/fuzz_*.cc, `make fuzz`)
// and the regression test that replays tests/regressions/<target>/* (tests/test_regressions.cc).
// Each returns normally for any input superl accepts or rejects with a superl::Error; anything
// else is a bug: another exception, an internal error (SUPERL_CHECK), a crash, a sanitizer
// report, a leak or a hang. An internal error aborts, so that libFuzzer keeps the input.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace superl::fuzz {

// bytes as a checkpoint file: decoded, then checked and run as eval and verify would
void checkpoint_input(const uint8_t* data, size_t size);
// bytes as a config.toml of a run: loaded, written back, and the written text loads to itself
void config_input(const uint8_t* data, size_t size);
// bytes as a command line, one argument per line: parsed and the train config resolved, as
// `superl ARGS` does before it runs anything
void cli_input(const uint8_t* data, size_t size);

// the targets by name ("checkpoint", "config", "cli"), for the regression test
using Input = void (*)(const uint8_t*, size_t);
Input input_of(const std::string& target);
std::vector<std::string> target_names();

// the arguments of a cli input: lines, at most 64, without the last newline
std::vector<std::string> cli_arguments(const uint8_t* data, size_t size);

}  // namespace superl::fuzz
