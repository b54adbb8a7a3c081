// checks on command-line flags beyond what CLI11 does, with one message each that names the flag
// and the reason: numeric values in range, unknown flags with the closest known one, unknown
// commands with the list of commands
#pragma once
#include <CLI/CLI.hpp>
#include <string>
#include <vector>

namespace superl {

// the values a numeric flag takes; command "" is every command
struct FlagRange {
  const char* command;
  const char* flag;
  double lo, hi;
  bool lo_open;  // (lo, hi] instead of [lo, hi]
};
// superl's numeric flags that take less than any value of their type
const std::vector<FlagRange>& flag_ranges();

// on every INT and FLOAT option of every subcommand of `app`: a validator that checks the text
// before CLI11 converts it, so that "abc", "1.5", "0" and "1e99" each get one message
// "--flag: '1.5' is not an integer" / "--flag: must be in [1, 4096] (got 0)"
void check_numeric_flags(CLI::App& app, const std::vector<FlagRange>& ranges = flag_ranges());

// for CLI11's ExtrasError: the first unknown flag with the closest known one (what follows an
// unknown flag is likely its value), else the first stray word; prefixed by the command's name
// unless it is `train` (the default command)
std::string unexpected_arguments_message(const CLI::App& cmd);

// "unknown command 'evl' (did you mean eval?); commands: train, eval, ..."
std::string unknown_command_message(const std::string& word,
                                    const std::vector<std::string>& commands);

}  // namespace superl
