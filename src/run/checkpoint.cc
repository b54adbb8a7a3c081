#include "run/checkpoint.h"

#include <cmath>
#include <cstdio>
#include <cstring>

#include "core/error.h"
#include "core/fs.h"
#include "core/serial.h"
#include "run/algorithms.h"
#include "sim/registry.h"

namespace superl {

uint64_t fnv1a64(const void* data, size_t n, uint64_t h) {
  const unsigned char* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < n; ++i) {
    h ^= p[i];
    h *= 0x100000001b3ull;
  }
  return h;
}

namespace {

constexpr uint32_t kMaxString = 256;
constexpr uint32_t kMaxLayers = 64;
constexpr uint32_t kMaxWidth = 1024;
constexpr uint64_t kMaxPayload = 1ull << 32;
constexpr int64_t kMaxEpisode = 1ll << 40;
constexpr uint32_t kMaxScores = 64;  // the head's scores text
// the longest possible header: magic, version, two strings, the shape, three u64
constexpr size_t kMaxHeader = 8 + 4 + 2 * (4 + kMaxString) + 4 + 2 * 4 * kMaxLayers + 3 * 8;

std::string label_of(const std::string& label) { return "checkpoint " + label; }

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

// a NaN or an infinity never enters a genome, not even from a file with a good checksum
void check_finite(const std::vector<float>& genome, const std::string& where) {
  for (size_t i = 0; i < genome.size(); ++i)
    if (!std::isfinite(genome[i]))
      throw Error(where + ": parameter " + std::to_string(i) + " of " +
                  std::to_string(genome.size()) + " is not finite");
}

// the parameters of an Mlp of these widths and activations (nn/mlp.h: weights, biases, and a
// gain and an offset per unit of a layer-normed layer), in 64 bits before any Mlp is built
uint64_t nparams_of(const std::vector<int>& sizes, const std::vector<Activation>& acts) {
  uint64_t n = 0;
  for (size_t i = 1; i < sizes.size(); ++i) {
    n += static_cast<uint64_t>(sizes[i - 1]) * sizes[i] + sizes[i];
    if (layer_normed(acts[i - 1])) n += 2 * static_cast<uint64_t>(sizes[i]);
  }
  return n;
}

// the "HEAD" section's content (format in checkpoint.h)
std::string encode_head(const PolicyHead& head) {
  Writer w;
  w.u32(static_cast<uint32_t>(head.kind));
  w.u32(static_cast<uint32_t>(head.nact));
  w.u32(head.dueling ? 1 : 0);
  w.u32(static_cast<uint32_t>(head.atoms));
  w.f64(head.vmin);
  w.f64(head.vmax);
  w.str(head.scores);
  return w.take();
}

// the "HEAD" section of a network whose last layer is `nout` wide; fails naming the field
PolicyHead decode_head(Reader& r, int nout) {
  PolicyHead h;
  const uint32_t kind = r.u32("head kind");
  if (kind > static_cast<uint32_t>(PolicyHead::Kind::kSquashedGaussian))
    r.fail("unknown head kind " + std::to_string(kind));
  h.kind = static_cast<PolicyHead::Kind>(kind);
  const uint32_t nact = r.u32("head actions"), dueling = r.u32("head dueling flag"),
                 atoms = r.u32("head atoms");
  if (nact == 0 || nact > kMaxWidth) r.fail("a head of " + std::to_string(nact) + " actions");
  if (dueling > 1) r.fail("head dueling flag " + std::to_string(dueling));
  if (atoms == 0 || atoms > kMaxWidth) r.fail("a head of " + std::to_string(atoms) + " atoms");
  h.nact = static_cast<int>(nact);
  h.dueling = dueling == 1;
  h.atoms = static_cast<int>(atoms);
  h.vmin = r.f64("head vmin");
  h.vmax = r.f64("head vmax");
  h.scores = r.str("head scores", kMaxScores);
  if (h.scores.empty() || printable(h.scores) != h.scores)
    r.fail("head scores '" + printable(h.scores) + "' are not a printable name");
  r.finish();
  const std::string problem = h.problem();
  if (!problem.empty()) r.fail("malformed head: " + problem);
  // the head and the network's shape say the same, or the file cannot be read either way
  if (h.nout() != nout)
    r.fail("its head (" + h.describe() + ") reads " + std::to_string(h.nout()) +
           " network outputs but the network has " + std::to_string(nout) +
           " (corrupt checkpoint)");
  return h;
}

// the "NORM" section's content (format in checkpoint.h)
std::string encode_normalizer(const std::optional<ObsNormalizer>& norm) {
  Writer w;
  if (!norm) {
    w.u32(0);
    return w.take();
  }
  w.u32(static_cast<uint32_t>(norm->size()));
  w.f64(norm->epsilon);
  w.f64(norm->clip);
  w.doubles(norm->mean.data(), norm->mean.size());
  w.doubles(norm->var.data(), norm->var.size());
  return w.take();
}

// the "NORM" section of a network that reads `nin` inputs; fails naming the field
std::optional<ObsNormalizer> decode_normalizer(Reader& r, int nin) {
  const uint32_t n = r.u32("normaliser size");
  if (n == 0) {
    r.finish();
    return std::nullopt;
  }
  if (n != static_cast<uint32_t>(nin))
    r.fail("a normaliser of " + std::to_string(n) + " inputs in front of a network of " +
           std::to_string(nin) + " (corrupt checkpoint)");
  ObsNormalizer norm;
  norm.epsilon = r.f64("normaliser epsilon");
  norm.clip = r.f64("normaliser clip");
  norm.mean.resize(n);
  norm.var.resize(n);
  r.doubles(norm.mean.data(), n, "normaliser means");
  r.doubles(norm.var.data(), n, "normaliser variances");
  r.finish();
  const std::string problem = norm.problem();
  if (!problem.empty()) r.fail("malformed normaliser: " + problem);
  return norm;
}

std::string encode(const PolicyCheckpoint& c, int64_t episode, const std::string* state) {
  SUPERL_CHECK(c.sizes.size() >= 2 && c.acts.size() + 1 == c.sizes.size(), "checkpoint shape");
  // every checkpoint of this format describes its head, as decode_head() reads it back
  SUPERL_CHECK(c.head && c.head->problem().empty() && c.head->nout() == c.sizes.back() &&
                   !c.head->scores.empty() && c.head->scores.size() <= kMaxScores &&
                   printable(c.head->scores) == c.head->scores,
               "checkpoint policy head");
  // sections: tag, u64 size, content; the policy section is the bare floats
  std::string body;
  auto section = [&body](const char* tag, const char* data, uint64_t n) {
    body.append(tag, 4);
    body.append(reinterpret_cast<const char*>(&n), 8);
    body.append(data, n);
  };
  section("PLCY", reinterpret_cast<const char*>(c.genome.data()), c.genome.size() * sizeof(float));
  const std::string head = encode_head(*c.head);
  section("HEAD", head.data(), head.size());
  SUPERL_CHECK(!c.normalizer || (c.normalizer->problem().empty() &&
                                 c.normalizer->size() == c.sizes.front()),
               "checkpoint normaliser");
  const std::string norm = encode_normalizer(c.normalizer);
  section("NORM", norm.data(), norm.size());
  if (state) section("TRAN", state->data(), state->size());

  Writer h;
  h.u64(0);  // magic, below
  h.u32(kCheckpointVersion);
  h.str(c.task);
  h.str(c.algo);
  h.u32(static_cast<uint32_t>(c.sizes.size()));
  for (int s : c.sizes) h.u32(static_cast<uint32_t>(s));
  for (Activation a : c.acts) h.u32(static_cast<uint32_t>(a));
  h.i64(episode);
  h.u64(body.size());
  std::string out = h.take();
  std::memcpy(&out[0], kCheckpointMagic, 8);
  const uint64_t checksum = fnv1a64(body.data(), body.size(), fnv1a64(out.data(), out.size()));
  out.append(reinterpret_cast<const char*>(&checksum), 8);
  out += body;
  return out;
}

// the header; throws naming the file. Reads only the header bytes.
CheckpointHeader parse_header(const std::string& bytes, const std::string& label) {
  Reader r(bytes, label_of(label));
  CheckpointHeader h;
  if (bytes.size() < 8)
    r.fail("truncated (" + std::to_string(bytes.size()) + " bytes, not even a header)");
  if (std::memcmp(bytes.data(), kCheckpointMagic, 8) != 0)
    r.fail("not a superl checkpoint (wrong magic)");
  r.u64("magic");
  h.version = r.u32("version");
  if (h.version == 0) r.fail("format version 0 is invalid");
  if (h.version > kCheckpointVersion)
    r.fail("format version " + std::to_string(h.version) + " is newer than this superl reads (" +
           std::to_string(kCheckpointVersion) + "); use a newer superl");
  h.task = r.str("task name", kMaxString);
  h.algo = r.str("algo name", kMaxString);
  // names this superl does not know are a corrupt or foreign header (version 1's checksum does
  // not cover the header)
  bool known_task = false, known_algo = false;
  for (const TaskSpec& t : task_specs()) known_task |= t.name == h.task;
  for (const AlgoSpec& a : algo_specs()) known_algo |= a.name == h.algo;
  if (!known_task) r.fail("unknown task '" + printable(h.task) + "' (corrupt header?)");
  if (!known_algo) r.fail("unknown algo '" + printable(h.algo) + "' (corrupt header?)");
  const uint32_t nsizes = r.u32("layer count");
  if (nsizes < 2 || nsizes > kMaxLayers)
    r.fail(std::to_string(nsizes) + " layer sizes (corrupt header)");
  for (uint32_t i = 0; i < nsizes; ++i) {
    const uint32_t s = r.u32("layer sizes");
    if (s == 0 || s > kMaxWidth)
      r.fail("layer width " + std::to_string(s) + " (corrupt header)");
    h.sizes.push_back(static_cast<int>(s));
  }
  for (uint32_t i = 0; i + 1 < nsizes; ++i) {
    const uint32_t a = r.u32("activations");
    if (a > static_cast<uint32_t>(kLastActivation))
      r.fail("unknown activation " + std::to_string(a));
    h.acts.push_back(static_cast<Activation>(a));
    if (layer_normed(h.acts.back()) && h.sizes[i + 1] < 2)
      r.fail("a layer norm over a layer of width 1 (corrupt header)");
  }
  if (h.version >= 2) {
    h.episode = r.i64("episode");
    if (h.episode < 0 || h.episode > kMaxEpisode)
      r.fail("episode " + std::to_string(h.episode) + " (corrupt header)");
  }
  h.payload = r.u64("payload size");
  h.checksum = r.u64("checksum");
  h.header_bytes = bytes.size() - r.left();
  if (h.payload > kMaxPayload)
    r.fail("payload of " + std::to_string(h.payload) + " bytes (corrupt header)");
  return h;
}

struct Decoded {
  CheckpointHeader header;
  PolicyCheckpoint policy;
  bool has_state = false;
  std::string state;
};

Decoded decode(const std::string& bytes, const std::string& label) {
  Decoded d;
  CheckpointHeader& h = d.header;
  h = parse_header(bytes, label);
  const std::string where = label_of(label);
  auto fail = [&](const std::string& why) -> void { throw Error(where + ": " + why); };
  const uint64_t nparams = nparams_of(h.sizes, h.acts);
  if (h.version == 1 && h.payload != nparams * sizeof(float))
    fail("payload of " + std::to_string(h.payload) + " bytes does not match the network's " +
         std::to_string(nparams) + " parameters");
  const size_t left = bytes.size() - h.header_bytes;
  if (left < h.payload)
    fail("truncated (" + std::to_string(left) + " of " + std::to_string(h.payload) +
         " payload bytes)");
  if (left > h.payload)
    fail(std::to_string(left - h.payload) + " unexpected bytes after the payload");
  const char* payload = bytes.data() + h.header_bytes;
  const uint64_t checksum =
      h.version == 1 ? fnv1a64(payload, h.payload)
                     : fnv1a64(payload, h.payload, fnv1a64(bytes.data(), h.header_bytes - 8));
  if (checksum != h.checksum) fail("checksum mismatch (the file is corrupt)");

  d.policy.task = h.task;
  d.policy.algo = h.algo;
  d.policy.sizes = h.sizes;
  d.policy.acts = h.acts;
  d.policy.genome.resize(nparams);
  if (h.version == 1) {
    std::memcpy(d.policy.genome.data(), payload, h.payload);
    check_finite(d.policy.genome, where);
    return d;
  }
  Reader r(payload, h.payload, where);
  Reader policy = r.section("PLCY", "policy");
  if (policy.left() != nparams * sizeof(float))
    policy.fail("a policy of " + std::to_string(policy.left()) + " bytes does not match the "
                "network's " + std::to_string(nparams) + " parameters");
  std::memcpy(d.policy.genome.data(), policy.cursor(), policy.left());
  check_finite(d.policy.genome, where);
  if (h.version >= 4) {
    Reader head = r.section("HEAD", "policy head");
    d.policy.head = decode_head(head, h.sizes.back());
  }
  if (h.version >= 5) {
    Reader norm = r.section("NORM", "observation normaliser");
    d.policy.normalizer = decode_normalizer(norm, h.sizes.front());
  }
  if (r.left() > 0) {
    Reader state = r.section("TRAN", "training state");
    d.has_state = true;
    d.state.assign(state.cursor(), state.left());
  }
  r.finish();
  return d;
}

std::string read_checkpoint_file(const std::string& path) {
  // the header says how long the file must be: nothing beyond that is read
  const CheckpointHeader h = parse_header(read_file_prefix(path, kMaxHeader, "checkpoint"), path);
  const uint64_t expected = h.header_bytes + h.payload;
  const uint64_t size = static_cast<uint64_t>(file_size(path));
  if (size < expected)
    throw Error(label_of(path) + ": truncated (" + std::to_string(size - h.header_bytes) + " of " +
                std::to_string(h.payload) + " payload bytes)");
  if (size > expected)
    throw Error(label_of(path) + ": " + std::to_string(size - expected) +
                " unexpected bytes after the payload");
  return read_file(path, expected, "checkpoint");
}

}  // namespace

std::string encode_checkpoint(const PolicyCheckpoint& c, int64_t episode) {
  return encode(c, episode, nullptr);
}

std::string encode_checkpoint(const TrainingCheckpoint& c) {
  return encode(c.policy, c.episode, &c.state);
}

PolicyCheckpoint decode_checkpoint(const std::string& bytes, const std::string& label) {
  return decode(bytes, label).policy;
}

TrainingCheckpoint decode_training_checkpoint(const std::string& bytes,
                                              const std::string& label) {
  Decoded d = decode(bytes, label);
  if (!d.has_state)
    throw Error(label_of(label) + ": holds a policy only (format version " +
                std::to_string(d.header.version) + ", no training state): a run cannot continue "
                "from it");
  TrainingCheckpoint c;
  c.policy = std::move(d.policy);
  c.episode = d.header.episode;
  c.version = d.header.version;
  c.state = std::move(d.state);
  return c;
}

CheckpointHeader decode_checkpoint_header(const std::string& bytes, const std::string& label) {
  return parse_header(bytes, label);
}

void save_checkpoint(const std::string& path, const PolicyCheckpoint& c, int64_t episode) {
  write_file_atomic(path, encode_checkpoint(c, episode));
}

void save_checkpoint(const std::string& path, const TrainingCheckpoint& c) {
  write_file_atomic(path, encode_checkpoint(c));
}

PolicyCheckpoint policy_checkpoint(const std::string& task, const std::string& algo,
                                   const Policy& policy) {
  PolicyCheckpoint c;
  c.task = task;
  c.algo = algo;
  const Mlp* net = policy.network();
  SUPERL_CHECK(net != nullptr, "policy exposes its network");
  c.sizes = net->sizes();
  c.acts = net->activations();
  c.head = policy.output_head();
  if (const ObsNormalizer* norm = policy.input_normalizer()) c.normalizer = *norm;
  c.genome.assign(policy.genome(), policy.genome() + policy.genome_size());
  return c;
}

PolicyCheckpoint load_checkpoint(const std::string& path) {
  return decode_checkpoint(read_checkpoint_file(path), path);
}

TrainingCheckpoint load_training_checkpoint(const std::string& path) {
  return decode_training_checkpoint(read_checkpoint_file(path), path);
}

CheckpointHeader load_checkpoint_header(const std::string& path) {
  return parse_header(read_file_prefix(path, kMaxHeader, "checkpoint"), path);
}

}  // namespace superl
