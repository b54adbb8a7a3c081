#include "core/fs.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include "core/error.h"

namespace superl {

namespace {

std::string parent_of(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

// makes a rename or a new file in `folder` durable
void fsync_folder(const std::string& folder, const std::string& path) {
  int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) throw Error("cannot write " + path + ": " + std::strerror(errno));
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  // some file systems cannot sync a folder; the rename itself has happened
  if (rc != 0 && err != EINVAL && err != EROFS)
    throw Error("cannot write " + path + ": " + std::strerror(err));
}

}  // namespace

void write_file_atomic(const std::string& path, const std::string& data) {
  // the temporary is in the same folder, so rename() replaces the old file in one step
  const std::string tmp = path + ".tmp." + std::to_string(getpid());
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw Error("cannot write " + path + ": " + std::strerror(errno));
  size_t done = 0;
  while (done < data.size()) {
    ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      int err = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      throw Error("cannot write " + path + ": " + std::strerror(err));
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) {
    int err = errno;
    ::close(fd);
    ::unlink(tmp.c_str());
    throw Error("cannot write " + path + ": " + std::strerror(err));
  }
  if (::close(fd) != 0) {
    int err = errno;
    ::unlink(tmp.c_str());
    throw Error("cannot write " + path + ": " + std::strerror(err));
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    int err = errno;
    ::unlink(tmp.c_str());
    throw Error("cannot write " + path + ": " + std::strerror(err));
  }
  fsync_folder(parent_of(path), path);
}

namespace {
// stat, and the file kinds no reader accepts: a folder, a device or socket
struct stat checked_stat(const std::string& path, const std::string& what) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) throw Error(what + std::strerror(errno));
  if (S_ISDIR(st.st_mode)) throw Error(what + "it is a folder");
  if (!S_ISREG(st.st_mode) && !S_ISFIFO(st.st_mode)) throw Error(what + "not a regular file");
  return st;
}
}  // namespace

std::string read_file(const std::string& path, size_t max_bytes, const std::string& kind) {
  const std::string what = "cannot read " + (kind.empty() ? "" : kind + " ") + path + ": ";
  const struct stat st = checked_stat(path, what);
  if (S_ISREG(st.st_mode) && static_cast<uint64_t>(st.st_size) > max_bytes)
    throw Error(what + std::to_string(st.st_size) + " bytes, more than the " +
                std::to_string(max_bytes) + " such a file may have");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(what + std::strerror(errno));
  // bounded even when the size was not known up front (a pipe)
  std::string data;
  char buf[1 << 16];
  while (in) {
    in.read(buf, sizeof buf);
    data.append(buf, static_cast<size_t>(in.gcount()));
    if (data.size() > max_bytes)
      throw Error(what + "more than the " + std::to_string(max_bytes) +
                  " bytes such a file may have");
  }
  if (in.bad()) throw Error(what + "read error");
  return data;
}

std::string read_file_prefix(const std::string& path, size_t max_bytes, const std::string& kind) {
  checked_stat(path, "cannot read " + (kind.empty() ? "" : kind + " ") + path + ": ");
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw Error("cannot read " + path + ": " + std::strerror(errno));
  std::string out(max_bytes, '\0');
  size_t done = 0;
  while (done < max_bytes) {
    ssize_t n = ::read(fd, &out[done], max_bytes - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      int err = errno;
      ::close(fd);
      throw Error("cannot read " + path + ": " + std::strerror(err));
    }
    if (n == 0) break;
    done += static_cast<size_t>(n);
  }
  ::close(fd);
  out.resize(done);
  return out;
}

long file_size(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) throw Error("cannot read " + path + ": " + std::strerror(errno));
  return static_cast<long>(st.st_size);
}

void truncate_file(const std::string& path, long size) {
  int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) throw Error("cannot truncate " + path + ": " + std::strerror(errno));
  if (::ftruncate(fd, size) != 0 || ::fsync(fd) != 0) {
    int err = errno;
    ::close(fd);
    throw Error("cannot truncate " + path + ": " + std::strerror(err));
  }
  ::close(fd);
}

std::vector<std::string> list_folder(const std::string& folder) {
  DIR* dir = ::opendir(folder.c_str());
  if (!dir) throw Error("cannot read folder " + folder + ": " + std::strerror(errno));
  std::vector<std::string> names;
  while (const dirent* e = ::readdir(dir)) {
    const std::string name = e->d_name;
    if (name != "." && name != "..") names.push_back(name);
  }
  ::closedir(dir);
  std::sort(names.begin(), names.end());
  return names;
}

void remove_file(const std::string& path) {
  if (::unlink(path.c_str()) != 0 && errno != ENOENT)
    throw Error("cannot remove " + path + ": " + std::strerror(errno));
}

void remove_empty_folder(const std::string& path) { ::rmdir(path.c_str()); }

bool path_exists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}

bool is_directory(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

void make_dirs(const std::string& path) {
  std::string cur;
  std::stringstream ss(path);
  std::string part;
  if (!path.empty() && path[0] == '/') cur = "/";
  while (std::getline(ss, part, '/')) {
    if (part.empty()) continue;
    cur += part;
    if (::mkdir(cur.c_str(), 0755) != 0 && errno != EEXIST)
      throw Error("cannot create folder " + cur + ": " + std::strerror(errno));
    if (!is_directory(cur))
      throw Error("cannot create folder " + path + ": " + cur + " exists and is not a folder");
    cur += "/";
  }
}

}  // namespace superl
