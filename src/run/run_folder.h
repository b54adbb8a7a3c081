// a run folder: runs/<task>__<algo>__<seed>__<time>/ with config.toml, episodes.csv,
// genetic.csv, summary.json, checkpoints/ and videos/ (README "A run folder"): its name, its
// checkpoints (names, the newest, pruning), its config.toml and its summary
#pragma once
#include <string>
#include <utility>
#include <vector>

#include "run/algorithms.h"

namespace superl {

struct TrainResult;

// a fresh folder <out>/<task>__<algo>__<seed>__<time>[-k] with its checkpoints/ folder
std::string make_run_folder(const std::string& out, const RunSettings& r);

// checkpoints/epNNNNNN.ckpt
std::string checkpoint_name(int episode);
// the periodic checkpoints of a run folder, by episode, oldest first (relative paths)
std::vector<std::pair<int, std::string>> periodic_checkpoints(const std::string& folder);
// the newest checkpoint of a run folder (relative path), or "" when there is none: periodic
// ones by their name, final.ckpt by its header; on a tie final.ckpt
std::string newest_checkpoint(const std::string& folder);
// removes all but the newest `keep` periodic checkpoints (keep 0: none removed)
void prune_checkpoints(const std::string& folder, int keep);
// removes what a crash left of checkpoints being written (their .tmp. files)
void remove_stale_temporaries(const std::string& folder);

// the resolved config.toml of a config: every key the algorithm reads, with its doc line
std::string config_text(const RunConfig& cfg);
// the resolved config of a run folder (its config.toml); UsageError when the folder is not a run
RunConfig read_run_config(const std::string& folder);

// a checkpoint belongs to the run whose config names its task and algo: throws superl::Error
// "checkpoint PATH is T/A but CONFIG says T'/A'" otherwise (`config` names the config file)
void check_checkpoint_run(const std::string& path, const std::string& task,
                          const std::string& algo, const RunSettings& run,
                          const std::string& config);

// the last column of a CSV row (wall_s)
double last_column(const std::string& row);

// summary.json: the result, and the build and machine the numbers came from
std::string summary_json(const TrainResult& r, const RunSettings& s);

}  // namespace superl
