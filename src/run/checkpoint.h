// checkpoint files: a header (magic, format version, task, algo, network shape, payload size,
// checksum) and a payload. Reading is bounded by the header's sizes and every field is checked
// before anything is used: a truncated, corrupt, foreign or mismatched file is a clear error.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "nn/mlp.h"

namespace superl {

constexpr char kCheckpointMagic[8] = {'S', 'U', 'P', 'E', 'R', 'L', 'C', 'K'};
constexpr uint32_t kCheckpointVersion = 1;

struct PolicyCheckpoint {
  std::string task;                 // registry name
  std::string algo;                 // --algo value
  std::vector<int> sizes;           // acting network widths, input first
  std::vector<Activation> acts;     // (sizes-1)
  std::vector<float> genome;        // the acting network's flat parameters
};

// 64-bit FNV-1a
uint64_t fnv1a64(const void* data, size_t n);

std::string encode_checkpoint(const PolicyCheckpoint& c);
// throws superl::Error "checkpoint LABEL: <reason>"
PolicyCheckpoint decode_checkpoint(const std::string& bytes, const std::string& label);

void save_checkpoint(const std::string& path, const PolicyCheckpoint& c);  // crash-safe
PolicyCheckpoint load_checkpoint(const std::string& path);

}  // namespace superl
