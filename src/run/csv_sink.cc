#include "run/csv_sink.h"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

#include "core/error.h"
#include "core/fs.h"

namespace superl {

namespace {
std::FILE* open_csv(const std::string& path, const char* header, bool append) {
  std::FILE* f = std::fopen(path.c_str(), append ? "a" : "w");
  if (!f) throw Error("cannot write " + path + ": " + std::strerror(errno));
  if (!append) std::fprintf(f, "%s\n", header);
  if (std::fflush(f) != 0) {
    const int err = errno;
    std::fclose(f);
    throw Error("cannot write " + path + ": " + std::strerror(err));
  }
  return f;
}
void check(std::FILE* f, const std::string& path) {
  if (std::ferror(f) || std::fflush(f) != 0)
    throw Error("cannot write " + path + ": " + std::strerror(errno));
}
// a fitness as genetic.csv writes it: a whole number (targets reached) as an integer, "7", as
// it always was; any other (a summed return) with 6 decimals, like episodes.csv's rewards
std::string fitness_text(double fitness) {
  char buf[64];
  if (std::isfinite(fitness) && fitness == std::trunc(fitness) && std::fabs(fitness) < 1e15)
    std::snprintf(buf, sizeof buf, "%lld", static_cast<long long>(fitness));
  else
    std::snprintf(buf, sizeof buf, "%.6f", fitness);
  return buf;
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

CsvSink::CsvSink(const std::string& folder, bool genetic, bool append) : folder_(folder) {
  episodes_ = open_csv(folder + "/episodes.csv", episodes_header(), append);
  try {
    if (genetic) genetic_ = open_csv(folder + "/genetic.csv", genetic_header(), append);
  } catch (...) {
    std::fclose(episodes_);
    throw;
  }
}

void CsvSink::sync() {
  for (auto [f, name] : {std::pair<std::FILE*, const char*>{episodes_, "/episodes.csv"},
                         {genetic_, "/genetic.csv"}}) {
    if (!f) continue;
    if (std::fflush(f) != 0 || ::fsync(fileno(f)) != 0)
      throw Error("cannot write " + folder_ + name + ": " + std::strerror(errno));
  }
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
  // the best member's fitness (a return may be negative: the maximum over members, not over 0)
  double best = o.members.empty() ? 0.0 : o.members[0].fitness;
  for (const auto& m : o.members) best = std::max(best, m.fitness);
  const double agent = o.members.empty() ? 0.0 : o.members[0].fitness;
  std::fprintf(genetic_, "%d,%d,%.3f,%s,%s,%d,%d,%d,%d,%.3f\n", g.episode, o.generation, o.mut_p,
               fitness_text(agent).c_str(), fitness_text(best).c_str(), o.winner,
               o.updated ? 1 : 0, g.cumulative_updates, o.transitions_shared, o.wall_seconds);
  check(genetic_, folder_ + "/genetic.csv");
}

void CsvSink::end() {
  check(episodes_, folder_ + "/episodes.csv");
  if (genetic_) check(genetic_, folder_ + "/genetic.csv");
}

CsvPrefix read_csv_prefix(const std::string& path, const char* header, long rows) {
  const std::string text = read_file(path);
  CsvPrefix out;
  const size_t line_end = text.find('\n');
  if (line_end == std::string::npos || text.compare(0, line_end, header) != 0)
    throw Error(path + ": not the CSV this run writes (its first line is not the header '" +
                std::string(header) + "')");
  size_t end = line_end + 1;
  while (static_cast<long>(out.rows.size()) < rows) {
    const size_t next = text.find('\n', end);
    if (next == std::string::npos) break;  // no complete line left
    out.rows.push_back(text.substr(end, next - end));
    end = next + 1;
  }
  if (static_cast<long>(out.rows.size()) < rows)
    throw Error(path + " has " + std::to_string(out.rows.size()) + " complete rows but the "
                "checkpoint was written after " + std::to_string(rows) + ": rows are missing, "
                "the run cannot continue without a gap");
  out.bytes = static_cast<long>(end);
  return out;
}

}  // namespace superl
