// files written so that a file under its final name is always whole
#pragma once
#include <string>

namespace superl {

// writes data to PATH.tmp.<pid> in the same folder, flushes and fsyncs it, then renames it to
// path; throws superl::Error naming the file and the reason (e.g. disk full), leaving any
// previous file at `path` untouched
void write_file_atomic(const std::string& path, const std::string& data);
std::string read_file(const std::string& path);  // throws superl::Error
bool path_exists(const std::string& path);
bool is_directory(const std::string& path);
// mkdir -p; throws superl::Error naming the folder
void make_dirs(const std::string& path);

}  // namespace superl
