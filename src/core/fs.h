// files written so that a file under its final name is always whole
#pragma once
#include <cstddef>
#include <string>
#include <vector>

namespace superl {

// writes data to PATH.tmp.<pid> in the same folder, fsyncs it, renames it to path and fsyncs
// the folder; throws superl::Error naming the file and the reason (e.g. disk full), removing
// the temporary and leaving any previous file at `path` untouched
void write_file_atomic(const std::string& path, const std::string& data);
// the whole file, at most max_bytes of it: a folder, a device, a larger file or a read error
// throws superl::Error "cannot read [KIND ]PATH: <reason>"; pipes are read up to max_bytes
std::string read_file(const std::string& path, size_t max_bytes = size_t(1) << 30,
                      const std::string& kind = "");
// at most max_bytes from the start of the file
std::string read_file_prefix(const std::string& path, size_t max_bytes,
                             const std::string& kind = "");
long file_size(const std::string& path);
// cuts the file to `size` bytes and fsyncs it
void truncate_file(const std::string& path, long size);
// the names in a folder (no . and ..), sorted
std::vector<std::string> list_folder(const std::string& folder);
// unlink; a missing file is not an error
void remove_file(const std::string& path);
// rmdir of an empty folder; a missing or non-empty one is left as it is (no error)
void remove_empty_folder(const std::string& path);
bool path_exists(const std::string& path);
bool is_directory(const std::string& path);
// mkdir -p; throws superl::Error naming the folder
void make_dirs(const std::string& path);

}  // namespace superl
