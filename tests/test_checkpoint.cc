// checkpoint files: round trip, and every kind of damage is rejected with a message
#include <catch2/catch.hpp>
#include <cstring>

#include "core/error.h"
#include "core/fs.h"
#include "core/serial.h"
#include "run/checkpoint.h"
#include "run_helpers.h"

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
  PolicyHead head;  // PPO's on the aquatic task: the 2 tanh outputs are the mean actions
  head.nact = 2;
  head.scores = "mean actions";
  c.head = head;
  return c;
}
std::string error_of(const std::string& bytes) {
  return test::error_message([&] { decode_checkpoint(bytes, "t.ckpt"); });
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

TEST_CASE("a layer-normed network's gains and offsets count in its genome", "[checkpoint]") {
  PolicyCheckpoint c = sample();
  c.algo = "erl";
  c.acts = {Activation::kLayerNormTanh, Activation::kTanh};
  CHECK_THAT(error_of(encode_checkpoint(c)), Catch::Contains("does not match"));
  c.genome.resize(c.genome.size() + 2 * 4, 1.0f);  // layer 0's 4 gains and 4 offsets
  const PolicyCheckpoint d = decode_checkpoint(encode_checkpoint(c), "t.ckpt");
  CHECK(d.acts == c.acts);
  CHECK(d.genome == c.genome);
  CHECK(static_cast<int>(d.genome.size()) == Mlp(d.sizes, d.acts).nparams());
  // a norm over one unit has no spread: a corrupt header, refused before any network is built
  c.sizes = {3, 1, 2};
  CHECK_THAT(error_of(encode_checkpoint(c)), Catch::Contains("a layer norm over a layer of width 1"));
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

namespace {
TrainingCheckpoint training_sample() {
  TrainingCheckpoint t;
  t.policy = sample();
  t.episode = 1234;
  Writer w;
  w.begin("TRNR");
  w.i64(1234);
  w.floats(std::vector<float>{1.0f, -0.0f, 3.5f});
  w.end();
  t.state = w.take();
  return t;
}
std::string training_error_of(const std::string& bytes) {
  return test::error_message([&] { decode_training_checkpoint(bytes, "t.ckpt"); });
}
}  // namespace

TEST_CASE("training checkpoint round trip, and the policy reader on it", "[checkpoint]") {
  const TrainingCheckpoint t = training_sample();
  const std::string bytes = encode_checkpoint(t);
  const TrainingCheckpoint back = decode_training_checkpoint(bytes, "t.ckpt");
  CHECK(back.episode == 1234);
  CHECK(back.state == t.state);
  CHECK(back.policy.genome == t.policy.genome);
  CHECK(encode_checkpoint(back) == bytes);  // byte-identical re-encoding
  // eval, render and verify read the policy section of the same file
  const PolicyCheckpoint p = decode_checkpoint(bytes, "t.ckpt");
  CHECK(p.genome == t.policy.genome);
  CHECK(p.sizes == t.policy.sizes);
  const CheckpointHeader h = decode_checkpoint_header(bytes, "t.ckpt");
  CHECK(h.episode == 1234);
  CHECK(h.version == kCheckpointVersion);
  CHECK(h.header_bytes + h.payload == bytes.size());
  // a bare policy cannot be resumed from
  CHECK_THAT(training_error_of(encode_checkpoint(sample())), Catch::Contains("holds a policy only"));
}

TEST_CASE("format version 1 files are still read as policies", "[checkpoint]") {
  // v1: magic, version 1, task, algo, shape, payload size, FNV-1a of the payload, the floats
  const PolicyCheckpoint c = sample();
  Writer w;
  w.u64(0);
  w.u32(1);
  w.str(c.task);
  w.str(c.algo);
  w.u32(static_cast<uint32_t>(c.sizes.size()));
  for (int s : c.sizes) w.u32(s);
  for (Activation a : c.acts) w.u32(static_cast<uint32_t>(a));
  const uint64_t payload = c.genome.size() * sizeof(float);
  w.u64(payload);
  w.u64(fnv1a64(c.genome.data(), payload));
  std::string v1 = w.take();
  std::memcpy(&v1[0], kCheckpointMagic, 8);
  v1.append(reinterpret_cast<const char*>(c.genome.data()), payload);
  const PolicyCheckpoint d = decode_checkpoint(v1, "v1.ckpt");
  CHECK(d.genome == c.genome);
  CHECK(d.task == "aquatic");
  CHECK_THAT(training_error_of(v1), Catch::Contains("format version 1"));
  v1[v1.size() - 2] ^= 1;
  CHECK_THAT(error_of(v1), Catch::Contains("checksum"));
}

TEST_CASE("damaged training checkpoints are rejected, reads bounded by the header",
          "[checkpoint]") {
  const std::string good = encode_checkpoint(training_sample());
  for (size_t n = 0; n < good.size(); ++n)
    CHECK_THAT(training_error_of(good.substr(0, n)), Catch::Contains("t.ckpt"));
  // any flipped byte after the magic and version: a clear error, never a crash
  for (size_t i = 12; i < good.size(); ++i) {
    std::string bad = good;
    bad[i] ^= 0x04;
    CHECK_THAT(training_error_of(bad), Catch::Contains("t.ckpt"));
  }
  // the episode field is covered by the checksum
  std::string episode = good;
  episode[decode_checkpoint_header(good, "t").header_bytes - 24] ^= 1;
  CHECK_THAT(training_error_of(episode), Catch::Contains("checksum"));

  // files: the header's sizes decide how much is read
  test::TempRoot tmp;
  const std::string path = tmp.path + "/t.ckpt";
  write_file_atomic(path, good.substr(0, good.size() - 1));
  CHECK_THROWS_WITH(load_training_checkpoint(path), Catch::Contains(path) &&
                                                        Catch::Contains("truncated"));
  write_file_atomic(path, good + std::string(1 << 20, 'x'));
  CHECK_THROWS_WITH(load_checkpoint(path), Catch::Contains("1048576 unexpected bytes"));
  write_file_atomic(path, "SUPERLC");
  CHECK_THROWS_WITH(load_checkpoint(path), Catch::Contains("truncated"));
  write_file_atomic(path, good);
  CHECK(load_training_checkpoint(path).episode == 1234);
}

TEST_CASE("the state reader checks every count and tag against the remaining bytes",
          "[checkpoint]") {
  Writer w;
  w.begin("ABCD");
  w.floats(std::vector<float>(5, 1.0f));
  w.i32(7);
  w.end();
  const std::string bytes = w.take();
  {
    Reader r(bytes, "f");
    Reader s = r.section("ABCD", "abcd");
    std::vector<float> v(4);
    CHECK_THROWS_WITH(s.floats(v, "weights"),
                      Catch::Contains("f, section abcd: weights: 5 elements where 4 are expected"));
  }
  {
    Reader r(bytes, "f");
    CHECK_THROWS_WITH(r.section("WXYZ", "wxyz"), Catch::Contains("found tag 'ABCD'"));
  }
  {
    // a huge count is refused before any copy: sizes come from the reader's own configuration
    Writer h;
    h.u64(1ull << 60);
    const std::string b = h.take();
    Reader r(b, "f");
    std::vector<float> v(3);
    CHECK_THROWS_WITH(r.floats(v, "replay"), Catch::Contains("1152921504606846976 elements"));
    Writer big;
    big.u64(3);
    const std::string b3 = big.take();
    Reader r3(b3, "f");
    CHECK_THROWS_WITH(r3.floats(v, "replay"), Catch::Contains("truncated (replay"));
  }
  {
    Reader r(bytes, "f");
    Reader s = r.section("ABCD", "abcd");
    std::vector<float> v(5);
    s.floats(v, "weights");
    CHECK(s.i32("count") == 7);
    s.finish();
    r.finish();
    Reader again(bytes, "f");
    CHECK_THROWS_WITH(again.finish(), Catch::Contains("unexpected bytes"));
  }
}
