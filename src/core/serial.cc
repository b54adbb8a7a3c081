#include "core/serial.h"

#include <cstring>

#include "core/error.h"

namespace superl {

// ---------------------------------------------------------------------------------------------
// writer

void Writer::str(const std::string& s) {
  u32(static_cast<uint32_t>(s.size()));
  raw(s.data(), s.size());
}

void Writer::array(const void* p, size_t n, size_t elem) {
  u64(n);
  if (n) raw(p, n * elem);
}

void Writer::rng(const Rng& r) {
  const Rng::State s = r.state();
  for (uint64_t x : s.s) u64(x);
  f64(s.spare);
  u64(s.has_spare);
}

void Writer::begin(const char* tag) {
  SUPERL_CHECK(std::strlen(tag) == 4, "section tags have 4 characters");
  raw(tag, 4);
  open_.push_back(out_.size());
  u64(0);
}

void Writer::end() {
  SUPERL_CHECK(!open_.empty(), "Writer::end() without begin()");
  const size_t at = open_.back();
  open_.pop_back();
  const uint64_t size = out_.size() - at - 8;
  std::memcpy(&out_[at], &size, 8);
}

// ---------------------------------------------------------------------------------------------
// reader

Reader::Reader(const char* data, size_t n, std::string label)
    : data_(data), n_(n), label_(std::move(label)) {}

void Reader::fail(const std::string& why) const { throw Error(label_ + ": " + why); }

void Reader::need(size_t n, const char* what) const {
  if (n_ - pos_ < n)
    fail(std::string("truncated (") + what + ": " + std::to_string(n) + " bytes needed, " +
         std::to_string(n_ - pos_) + " left)");
}

#define SUPERL_READ(type, n)             \
  need(n, what);                         \
  type v;                                \
  std::memcpy(&v, data_ + pos_, n);      \
  pos_ += n;                             \
  return v

uint8_t Reader::u8(const char* what) { SUPERL_READ(uint8_t, 1); }
uint32_t Reader::u32(const char* what) { SUPERL_READ(uint32_t, 4); }
int32_t Reader::i32(const char* what) { SUPERL_READ(int32_t, 4); }
uint64_t Reader::u64(const char* what) { SUPERL_READ(uint64_t, 8); }
int64_t Reader::i64(const char* what) { SUPERL_READ(int64_t, 8); }
double Reader::f64(const char* what) { SUPERL_READ(double, 8); }
#undef SUPERL_READ

bool Reader::flag(const char* what) {
  const uint8_t v = u8(what);
  if (v > 1) fail(std::string(what) + " is " + std::to_string(v) + ", not 0 or 1");
  return v != 0;
}

std::string Reader::str(const char* what, size_t max_size) {
  const uint32_t n = u32(what);
  if (n > max_size)
    fail(std::string(what) + " is " + std::to_string(n) + " bytes long (at most " +
         std::to_string(max_size) + ")");
  need(n, what);
  std::string s(data_ + pos_, n);
  pos_ += n;
  return s;
}

void Reader::array(void* out, size_t n, size_t elem, const char* what) {
  const uint64_t stored = u64(what);
  if (stored != n)
    fail(std::string(what) + ": " + std::to_string(stored) + " elements where " +
         std::to_string(n) + " are expected (sizes do not match the run's configuration)");
  need(n * elem, what);
  if (n) std::memcpy(out, data_ + pos_, n * elem);
  pos_ += n * elem;
}

void Reader::rng(Rng& r, const char* what) {
  Rng::State s;
  for (uint64_t& x : s.s) x = u64(what);
  s.spare = f64(what);
  s.has_spare = u64(what);
  if (s.has_spare > 1) fail(std::string(what) + ": bad random stream state");
  if ((s.s[0] | s.s[1] | s.s[2] | s.s[3]) == 0)
    fail(std::string(what) + ": all-zero random stream state");
  r.set_state(s);
}

Reader Reader::section(const char* tag, const char* name) {
  need(12, name);
  if (std::memcmp(data_ + pos_, tag, 4) != 0)
    fail(std::string("section ") + name + " (tag " + tag + ") expected, found tag '" +
         std::string(data_ + pos_, 4) + "'");
  pos_ += 4;
  const uint64_t size = u64(name);
  need(static_cast<size_t>(size), name);
  Reader sub(data_ + pos_, static_cast<size_t>(size), label_ + ", section " + name);
  pos_ += static_cast<size_t>(size);
  return sub;
}

void Reader::finish() const {
  if (pos_ != n_) fail(std::to_string(n_ - pos_) + " unexpected bytes at the end");
}

}  // namespace superl
