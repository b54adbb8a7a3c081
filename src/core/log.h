// human output goes to stderr
#pragma once
#include <cstdio>
#include <string>

namespace superl {

inline void log_line(const std::string& s) { std::fprintf(stderr, "%s\n", s.c_str()); }
inline void warn(const std::string& s) { std::fprintf(stderr, "superl: warning: %s\n", s.c_str()); }

}  // namespace superl
