#include "core/flags.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "core/config.h"

namespace superl {

const std::vector<FlagRange>& flag_ranges() {
  static const std::vector<FlagRange> ranges = {
      {"", "--episodes", 1, 1e8, false},
      {"", "--threads", 1, 4096, false},
      {"", "--seed", 0, 2147483647, false},  // as run.seed
      {"train", "--video-every", 0, 1e8, false},
      {"train", "--checkpoint-every", 0, 1e8, false},
      {"train", "--keep-checkpoints", 0, 1e6, false},
      {"bench", "--seconds", 1e-3, 3600, false},
      {"verify", "--depth", 0, 200, false},
      {"verify", "--max-boxes", 0, 1e15, false},
      {"verify", "--samples", 0, 1e12, false},
      {"verify", "--bab-from", 0, 200, false},
      {"verify", "--bab-budget", 1, 1e12, false},
      {"verify", "--max-domains", 0, 1e15, false},
      {"verify", "--confidence", 0, 0.999999, true},
      {"render", "--speed", 0, 100, true},
  };
  return ranges;
}

namespace {

std::string number_text(double v, bool integer) {
  char buf[40];
  std::snprintf(buf, sizeof buf, integer ? "%.0f" : "%g", v);
  return buf;
}

CLI::Validator numeric_validator(bool integer, double lo, double hi, bool lo_open) {
  const std::string range = std::string(lo_open ? "(" : "[") + number_text(lo, integer) + ", " +
                            number_text(hi, integer) + "]";
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        errno = 0;
        char* end = nullptr;
        const double v = integer ? static_cast<double>(std::strtoll(text.c_str(), &end, 10))
                                 : std::strtod(text.c_str(), &end);
        if (text.empty() || *end != 0 || !std::isfinite(v) ||
            (errno == ERANGE && (integer || std::fabs(v) > 1.0)))
          return "'" + text + "' is not " + (integer ? "an integer" : "a number");
        if (v < lo || v > hi || (lo_open && v == lo))
          return "must be in " + range + " (got " + text + ")";
        return "";
      },
      "");
}

}  // namespace

void check_numeric_flags(CLI::App& app, const std::vector<FlagRange>& ranges) {
  for (CLI::App* cmd : app.get_subcommands([](CLI::App*) { return true; })) {
    for (CLI::Option* o : cmd->get_options()) {
      const std::string type = o->get_type_name();
      const bool integer = type == "INT";
      if (!integer && type != "FLOAT") continue;
      // unlisted flags: any value of the type (int for INT)
      double lo = integer ? -2147483648.0 : -1e300, hi = integer ? 2147483647.0 : 1e300;
      bool lo_open = false;
      for (const FlagRange& r : ranges)
        if (o->get_name() == r.flag && (!*r.command || cmd->get_name() == r.command))
          lo = r.lo, hi = r.hi, lo_open = r.lo_open;
      o->check(numeric_validator(integer, lo, hi, lo_open));
    }
  }
}

std::string unexpected_arguments_message(const CLI::App& cmd) {
  const std::vector<std::string> rest = cmd.remaining();
  const std::string where = cmd.get_name() == "train" ? "" : cmd.get_name() + ": ";
  for (const std::string& arg : rest) {
    if (arg.size() < 2 || arg[0] != '-') continue;
    std::vector<std::string> names;
    for (const CLI::Option* o : cmd.get_options())
      for (const auto& n : o->get_lnames()) names.push_back("--" + n);
    const std::string best = closest(arg.substr(0, arg.find('=')), names);
    return where + "unknown flag " + arg + (best.empty() ? "" : " (did you mean " + best + "?)");
  }
  return where + "unexpected argument '" + (rest.empty() ? std::string() : rest.front()) + "'";
}

std::string unknown_command_message(const std::string& word,
                                    const std::vector<std::string>& commands) {
  const std::string hint = closest(word, commands);
  std::string all;
  for (const auto& c : commands) all += (all.empty() ? "" : ", ") + c;
  return "unknown command '" + word + "'" + (hint.empty() ? "" : " (did you mean " + hint + "?)") +
         "; commands: " + all;
}

}  // namespace superl
