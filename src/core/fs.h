// files written so that a file under its final name is always whole
#pragma once
#include <cstddef>
#include <string>

namespace superl {

// writes data to PATH.tmp.<pid> in the same folder, flushes and fsyncs it, then renames it to
// path; throws superl::Error naming the file and the reason (e.g. disk full), leaving any
// previous file at `path` untouched
void write_file_atomic(const std::string& path, const std::string& data);
// the whole file, at most max_bytes of it: a folder, a device, a larger file or a read error
// throws superl::Error "cannot read [KIND ]PATH: <reason>"; pipes are read up to max_bytes
std::string read_file(const std::string& path, size_t max_bytes = size_t(1) << 30,
                      const std::string& kind = "");
bool path_exists(const std::string& path);
bool is_directory(const std::string& path);
// mkdir -p; throws superl::Error naming the folder
void make_dirs(const std::string& path);

}  // namespace superl
