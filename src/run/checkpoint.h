// checkpoint files: a header (magic, format version, task, algo, acting network shape,
// episodes trained, payload size, checksum) and a payload of tagged sections. Reading is
// bounded by the header's sizes and every field is checked before anything is used: a
// truncated, corrupt, foreign or mismatched file is a clear error naming the file.
//
// format version 8 (all numbers in the machine's byte order, little-endian on x86 and arm):
//   char[8]  magic "SUPERLCK"
//   u32      version (8)
//   u32+str  task, algo                              (each at most 256 bytes)
//   u32      nsizes; u32 sizes[nsizes]               acting network widths, input first
//   u32      acts[nsizes - 1]                        Activation after each layer (nn/mlp.h:
//                                                    0 linear, 1 relu, 2 tanh, 3 elu,
//                                                    4 layernorm-tanh, 5 layernorm-elu; 3-5
//                                                    since the networks of ERL's form)
//   u64      episode                                 training episodes done (0: a bare policy)
//   u64      payload size
//   u64      checksum: FNV-1a 64 of every header byte before it, then of the payload
//   payload  sections, each char[4] tag, u64 size, content:
//     "PLCY" the acting network's flat parameters, float[nparams]   (always, first)
//     "HEAD" how the network's outputs read as action scores (rl/learner.h PolicyHead),
//            36 + length(scores) bytes:                              (always, second)
//              u32 kind        0 direct, 1 dueling (V + A - mean A), 2 distributional (C51),
//                              3 squashed Gaussian (SAC: nact means, then nact log-std parameters)
//              u32 nact        actions scored (discrete) or action values (continuous)
//              u32 dueling     1: the outputs are [V, A...] (kind 1; kind 2 per atom), else 0
//              u32 atoms       C51 support size K (kind 2, >= 2), else 1
//              f64 vmin, vmax  C51 support [vmin, vmax] (kind 2), else 0, 0
//              u32+str scores  what the scores are: "Q values", "logits", "mean actions"
//                              (at most 64 printable bytes)
//            the head reads (dueling ? 1 + nact : nact) * atoms outputs: the network's last
//            width, or the file is refused
//     "NORM" the observation normaliser the policy applies before its network (rl/normalizer.h):
//              u32 n           0: none (the network reads observations as they are), else
//                              the network's input width
//              f64 epsilon, clip; u64 n, f64 mean[n]; u64 n, f64 var[n]   (n > 0 only)
//                                                                    (always, third; format 5)
//     "TRAN" the training state (run/run_state.h)                    (training checkpoints)
// eval, render and verify read the policy, head and normaliser sections; `train --resume` needs
// all. checkpoints/best.ckpt is a file of the policy sections alone (episode: the training
// episodes after which it was taken). Version 7 is the same file without the candidates for
// best.ckpt in TRAN (run/run_state.h): a run resumed from it keeps candidates from then on.
// Version 6 is the same file without the champion's test windows in TRAN (run/run_state.h):
// a run of a strategy that reports a champion resumes with them empty, and ERL's family with the
// learner's policy as the run's until its next generation. Version 5 is the same file with a training state of one environment between episodes (no
// "ENVS" in TRAN, run/run_state.h): read as it is, and resumed. Version 4 is the same file without
// "NORM" (no policy of it normalises its input). Version 3 is the same file without "HEAD": the
// head is the run's config's (config.toml), or the algorithm's defaults for a bare checkpoint, as
// it was before version 4. Version 2 is version 3 with another trainer section inside TRAN (a hash
// of config.toml's text instead of the numerics version and the config values, run/trainer.cc):
// read as it is, and resumed when the run's config.toml is the one it was written with. Version 1
// files (the same header without `episode`, the payload the bare parameters) are still read as
// policies.
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "nn/mlp.h"
#include "rl/learner.h"
#include "rl/normalizer.h"

namespace superl {

constexpr char kCheckpointMagic[8] = {'S', 'U', 'P', 'E', 'R', 'L', 'C', 'K'};
constexpr uint32_t kCheckpointVersion = 8;

struct PolicyCheckpoint {
  std::string task;                 // registry name
  std::string algo;                 // --algo value
  std::vector<int> sizes;           // acting network widths, input first
  std::vector<Activation> acts;     // (sizes-1)
  std::vector<float> genome;        // the acting network's flat parameters
  // how the network's outputs read as scores: always written; absent in files of format 1 to 3
  std::optional<PolicyHead> head;
  // the transform the policy applies to observations first (Policy::input_normalizer), if any
  std::optional<ObsNormalizer> normalizer;
};

// a checkpoint a run can continue from
struct TrainingCheckpoint {
  PolicyCheckpoint policy;
  int64_t episode = 0;   // training episodes done
  uint32_t version = 0;  // the file's format version (set when read; written as the current)
  std::string state;     // the content of the "TRAN" section
};

// the header alone (choosing the newest checkpoint without reading whole files)
struct CheckpointHeader {
  uint32_t version = 0;
  std::string task, algo;
  std::vector<int> sizes;
  std::vector<Activation> acts;
  int64_t episode = 0;
  uint64_t payload = 0;   // payload bytes
  uint64_t checksum = 0;
  size_t header_bytes = 0;  // where the payload starts
};

// 64-bit FNV-1a, continuing from `h` (the offset basis for a fresh hash)
uint64_t fnv1a64(const void* data, size_t n, uint64_t h = 0xcbf29ce484222325ull);

// the policy sections only; `episode`: the training episodes after which the policy was taken
// (0: a bare policy)
std::string encode_checkpoint(const PolicyCheckpoint& c, int64_t episode = 0);
std::string encode_checkpoint(const TrainingCheckpoint& c);  // policy and training state
// throw superl::Error "checkpoint LABEL: <reason>"
PolicyCheckpoint decode_checkpoint(const std::string& bytes, const std::string& label);
TrainingCheckpoint decode_training_checkpoint(const std::string& bytes, const std::string& label);
CheckpointHeader decode_checkpoint_header(const std::string& bytes, const std::string& label);

void save_checkpoint(const std::string& path, const PolicyCheckpoint& c,  // crash-safe
                     int64_t episode = 0);
void save_checkpoint(const std::string& path, const TrainingCheckpoint& c);  // crash-safe
// read at most what the header announces; the file must be exactly that long
PolicyCheckpoint load_checkpoint(const std::string& path);
// the policy section of `policy`, a run's of task and algo: its acting network, head,
// normaliser and genome
PolicyCheckpoint policy_checkpoint(const std::string& task, const std::string& algo,
                                   const Policy& policy);
TrainingCheckpoint load_training_checkpoint(const std::string& path);
CheckpointHeader load_checkpoint_header(const std::string& path);

}  // namespace superl
