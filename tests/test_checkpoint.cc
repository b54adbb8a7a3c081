// checkpoint files: round trip, and every kind of damage is rejected with a message
#include <catch2/catch.hpp>
#include <cstring>

#include "core/error.h"
#include "run/checkpoint.h"

using namespace superl;

namespace {
PolicyCheckpoint sample() {
  PolicyCheckpoint c;
  c.task = "aquatic";
  c.algo = "gppo";
  c.sizes = {3, 4, 2};
  c.acts = {Activation::kTanh, Activation::kTanh};
  c.genome.resize(3 * 4 + 4 + 4 * 2 + 2);
  for (size_t i = 0; i < c.genome.size(); ++i) c.genome[i] = 0.25f * i - 1.0f;
  return c;
}
std::string error_of(const std::string& bytes) {
  try {
    decode_checkpoint(bytes, "t.ckpt");
  } catch (const Error& e) {
    return e.what();
  }
  return "<accepted>";
}
}  // namespace

TEST_CASE("checkpoint round trip", "[checkpoint]") {
  PolicyCheckpoint c = sample();
  PolicyCheckpoint d = decode_checkpoint(encode_checkpoint(c), "t.ckpt");
  CHECK(d.task == c.task);
  CHECK(d.algo == c.algo);
  CHECK(d.sizes == c.sizes);
  CHECK(d.acts == c.acts);
  CHECK(d.genome == c.genome);
}

TEST_CASE("damaged checkpoints are rejected", "[checkpoint]") {
  const std::string good = encode_checkpoint(sample());
  // every truncation point
  for (size_t n = 0; n < good.size(); ++n)
    CHECK_THAT(error_of(good.substr(0, n)), Catch::Contains("t.ckpt"));
  CHECK_THAT(error_of(good.substr(0, good.size() - 3)), Catch::Contains("truncated"));
  // a flipped payload byte
  std::string flipped = good;
  flipped[flipped.size() - 5] ^= 0x10;
  CHECK_THAT(error_of(flipped), Catch::Contains("checksum"));
  // wrong magic
  std::string magic = good;
  magic[0] = 'X';
  CHECK_THAT(error_of(magic), Catch::Contains("wrong magic"));
  // newer version
  std::string newer = good;
  uint32_t v = kCheckpointVersion + 1;
  std::memcpy(&newer[8], &v, 4);
  CHECK_THAT(error_of(newer), Catch::Contains("newer"));
  // trailing garbage
  CHECK_THAT(error_of(good + "xx"), Catch::Contains("unexpected bytes"));
  // sizes that do not match the payload
  PolicyCheckpoint wrong = sample();
  wrong.genome.pop_back();
  CHECK_THAT(error_of(encode_checkpoint(wrong)), Catch::Contains("does not match"));
}
