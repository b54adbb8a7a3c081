#include "run/checkpoint.h"

#include <cmath>
#include <cstdio>
#include <cstring>

#include "core/error.h"
#include "core/fs.h"
#include "rl/algos.h"
#include "sim/registry.h"

namespace superl {

uint64_t fnv1a64(const void* data, size_t n) {
  const unsigned char* p = static_cast<const unsigned char*>(data);
  uint64_t h = 0xcbf29ce484222325ull;
  for (size_t i = 0; i < n; ++i) {
    h ^= p[i];
    h *= 0x100000001b3ull;
  }
  return h;
}

namespace {

constexpr uint32_t kMaxString = 256;
constexpr uint32_t kMaxLayers = 64;
constexpr uint64_t kMaxPayload = 1ull << 32;

void put_u32(std::string& out, uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); }
void put_u64(std::string& out, uint64_t v) { out.append(reinterpret_cast<const char*>(&v), 8); }
void put_str(std::string& out, const std::string& s) {
  put_u32(out, static_cast<uint32_t>(s.size()));
  out += s;
}

// a name from a file, safe to print: other bytes as \xHH
std::string printable(const std::string& s) {
  std::string out;
  for (unsigned char ch : s) {
    if (ch >= 0x20 && ch < 0x7f) {
      out += static_cast<char>(ch);
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", ch);
      out += buf;
    }
  }
  return out;
}

// a bounded reader: every read checks that the bytes are there
class Reader {
 public:
  Reader(const std::string& bytes, const std::string& label) : b_(bytes), label_(label) {}
  void need(size_t n, const char* what) {
    if (b_.size() - pos_ < n)
      throw Error("checkpoint " + label_ + ": truncated (" + what + " missing)");
  }
  uint32_t u32(const char* what) {
    need(4, what);
    uint32_t v;
    std::memcpy(&v, b_.data() + pos_, 4);
    pos_ += 4;
    return v;
  }
  uint64_t u64(const char* what) {
    need(8, what);
    uint64_t v;
    std::memcpy(&v, b_.data() + pos_, 8);
    pos_ += 8;
    return v;
  }
  std::string str(const char* what) {
    uint32_t n = u32(what);
    if (n > kMaxString)
      throw Error("checkpoint " + label_ + ": " + what + " is " + std::to_string(n) +
                  " bytes long (corrupt header)");
    need(n, what);
    std::string s = b_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  const char* here() const { return b_.data() + pos_; }
  size_t left() const { return b_.size() - pos_; }
  void skip(size_t n) { pos_ += n; }

 private:
  const std::string& b_;
  const std::string& label_;
  size_t pos_ = 0;
};

}  // namespace

std::string encode_checkpoint(const PolicyCheckpoint& c) {
  std::string out(kCheckpointMagic, 8);
  put_u32(out, kCheckpointVersion);
  put_str(out, c.task);
  put_str(out, c.algo);
  put_u32(out, static_cast<uint32_t>(c.sizes.size()));
  for (int s : c.sizes) put_u32(out, static_cast<uint32_t>(s));
  for (Activation a : c.acts) put_u32(out, static_cast<uint32_t>(a));
  const uint64_t payload = c.genome.size() * sizeof(float);
  put_u64(out, payload);
  put_u64(out, fnv1a64(c.genome.data(), payload));
  out.append(reinterpret_cast<const char*>(c.genome.data()), payload);
  return out;
}

PolicyCheckpoint decode_checkpoint(const std::string& bytes, const std::string& label) {
  Reader r(bytes, label);
  r.need(8, "magic");
  if (std::memcmp(r.here(), kCheckpointMagic, 8) != 0)
    throw Error("checkpoint " + label + ": not a superl checkpoint (wrong magic)");
  r.skip(8);
  const uint32_t version = r.u32("version");
  if (version > kCheckpointVersion)
    throw Error("checkpoint " + label + ": format version " + std::to_string(version) +
                " is newer than this superl reads (" + std::to_string(kCheckpointVersion) + ")");
  if (version == 0) throw Error("checkpoint " + label + ": format version 0 is invalid");
  PolicyCheckpoint c;
  c.task = r.str("task name");
  c.algo = r.str("algo name");
  // the checksum covers the payload only: names this superl does not know are a corrupt header
  bool known_task = false, known_algo = false;
  for (const TaskSpec& t : task_specs()) known_task |= t.name == c.task;
  for (const AlgoSpec& a : algo_specs()) known_algo |= a.name == c.algo;
  if (!known_task)
    throw Error("checkpoint " + label + ": unknown task '" + printable(c.task) +
                "' (corrupt header?)");
  if (!known_algo)
    throw Error("checkpoint " + label + ": unknown algo '" + printable(c.algo) +
                "' (corrupt header?)");
  const uint32_t nsizes = r.u32("layer count");
  if (nsizes < 2 || nsizes > kMaxLayers)
    throw Error("checkpoint " + label + ": " + std::to_string(nsizes) +
                " layer sizes (corrupt header)");
  uint64_t nparams = 0;
  for (uint32_t i = 0; i < nsizes; ++i) {
    uint32_t s = r.u32("layer sizes");
    if (s == 0 || s > 1024)
      throw Error("checkpoint " + label + ": layer width " + std::to_string(s) + " (corrupt header)");
    c.sizes.push_back(static_cast<int>(s));
    if (i > 0) nparams += static_cast<uint64_t>(c.sizes[i - 1]) * s + s;
  }
  for (uint32_t i = 0; i + 1 < nsizes; ++i) {
    uint32_t a = r.u32("activations");
    if (a > static_cast<uint32_t>(Activation::kTanh))
      throw Error("checkpoint " + label + ": unknown activation " + std::to_string(a));
    c.acts.push_back(static_cast<Activation>(a));
  }
  const uint64_t payload = r.u64("payload size");
  const uint64_t checksum = r.u64("checksum");
  if (payload > kMaxPayload || payload != nparams * sizeof(float))
    throw Error("checkpoint " + label + ": payload of " + std::to_string(payload) +
                " bytes does not match the network's " + std::to_string(nparams) + " parameters");
  if (r.left() < payload)
    throw Error("checkpoint " + label + ": truncated (" + std::to_string(r.left()) + " of " +
                std::to_string(payload) + " payload bytes)");
  if (r.left() > payload)
    throw Error("checkpoint " + label + ": " + std::to_string(r.left() - payload) +
                " unexpected bytes after the payload");
  if (fnv1a64(r.here(), payload) != checksum)
    throw Error("checkpoint " + label + ": checksum mismatch (the file is corrupt)");
  c.genome.resize(nparams);
  std::memcpy(c.genome.data(), r.here(), payload);
  // a NaN or an infinity never enters a genome, not even from a file with a good checksum
  for (size_t i = 0; i < c.genome.size(); ++i)
    if (!std::isfinite(c.genome[i]))
      throw Error("checkpoint " + label + ": parameter " + std::to_string(i) + " of " +
                  std::to_string(c.genome.size()) + " is not finite");
  return c;
}

void save_checkpoint(const std::string& path, const PolicyCheckpoint& c) {
  write_file_atomic(path, encode_checkpoint(c));
}

PolicyCheckpoint load_checkpoint(const std::string& path) {
  // the largest header plus the largest payload decode accepts: a bigger file is not read
  return decode_checkpoint(read_file(path, kMaxPayload + 4096, "checkpoint"), path);
}

}  // namespace superl
