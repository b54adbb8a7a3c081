#include "io/csv_sink.h"

#include <cerrno>
#include <cstring>

#include "core/error.h"

namespace superl {

namespace {
std::FILE* open_csv(const std::string& path, const char* header) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw Error("cannot write " + path + ": " + std::strerror(errno));
  std::fprintf(f, "%s\n", header);
  std::fflush(f);
  return f;
}
void check(std::FILE* f, const std::string& path) {
  if (std::ferror(f) || std::fflush(f) != 0)
    throw Error("cannot write " + path + ": " + std::strerror(errno));
}
}  // namespace

const char* CsvSink::episodes_header() {
  return "episode,env_steps,steps,reward,dense_reward,success,reason,success_rate,exploration,"
         "wall_s";
}
const char* CsvSink::genetic_header() {
  return "episode,generation,mut_p,agent_fitness,best_fitness,winner,updated,cumulative_updates,"
         "transitions_shared,eval_wall_s";
}

CsvSink::CsvSink(const std::string& folder, bool genetic) : folder_(folder) {
  episodes_ = open_csv(folder + "/episodes.csv", episodes_header());
  if (genetic) genetic_ = open_csv(folder + "/genetic.csv", genetic_header());
}

CsvSink::~CsvSink() {
  if (episodes_) std::fclose(episodes_);
  if (genetic_) std::fclose(genetic_);
}

void CsvSink::episode(const EpisodeRecord& e) {
  std::fprintf(episodes_, "%d,%ld,%d,%.6f,%.6f,%d,%s,%.4f,%.6f,%.3f\n", e.episode, e.env_steps,
               e.steps, e.reward, e.dense_reward, e.success ? 1 : 0, e.reason.c_str(),
               e.success_rate, e.exploration, e.wall_s);
  check(episodes_, folder_ + "/episodes.csv");
}

void CsvSink::genetic(const GeneticRecord& g) {
  if (!genetic_) return;
  const GeneticOutcome& o = g.outcome;
  int best = 0;
  for (const auto& m : o.members) best = std::max(best, m.fitness);
  std::fprintf(genetic_, "%d,%d,%.3f,%d,%d,%d,%d,%d,%d,%.3f\n", g.episode, o.generation, o.mut_p,
               o.members.empty() ? 0 : o.members[0].fitness, best, o.winner, o.updated ? 1 : 0,
               g.cumulative_updates, o.transitions_shared, o.wall_seconds);
  check(genetic_, folder_ + "/genetic.csv");
}

void CsvSink::end() {
  check(episodes_, folder_ + "/episodes.csv");
  if (genetic_) check(genetic_, folder_ + "/genetic.csv");
}

}  // namespace superl
