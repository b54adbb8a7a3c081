// errors at the boundary: every failure the user can cause is one of these, with a message that
// names the thing (flag, key, file) and the reason. main() prints it and exits with its code.
#pragma once
#include <stdexcept>
#include <string>

namespace superl {

// exit codes: 2 for usage errors (flags, values, config keys), 1 for everything else
enum ExitCode { kExitOk = 0, kExitFailure = 1, kExitUsage = 2 };

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message, int exit_code = kExitFailure)
      : std::runtime_error(message), exit_code_(exit_code) {}
  int exit_code() const { return exit_code_; }

 private:
  int exit_code_;
};

// a bad flag, value or config key
class UsageError : public Error {
 public:
  explicit UsageError(const std::string& message) : Error(message, kExitUsage) {}
};

// an internal invariant; failing one is a bug in superl, never the user's input
#define SUPERL_CHECK(cond, msg)                                                        \
  do {                                                                                 \
    if (!(cond))                                                                       \
      throw ::superl::Error(std::string("internal error: ") + (msg) + " (" #cond ", " + \
                            __FILE__ + ":" + std::to_string(__LINE__) + ")");          \
  } while (0)

}  // namespace superl
