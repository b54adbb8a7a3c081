#include "run/csv_sink.h"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

#include "core/error.h"
#include "core/fs.h"

namespace superl {

namespace {
std::FILE* open_csv(const std::string& path, const std::string& header, bool append) {
  std::FILE* f = std::fopen(path.c_str(), append ? "a" : "w");
  if (!f) throw Error("cannot write " + path + ": " + std::strerror(errno));
  if (!append) std::fprintf(f, "%s\n", header.c_str());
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
std::string CsvSink::genetic_header(const std::vector<std::string>& columns) {
  std::string header = "episode";
  for (const std::string& c : columns) header += "," + c;
  return header;
}

CsvSink::CsvSink(const std::string& folder, const std::vector<std::string>& genetic_columns,
                 bool append)
    : folder_(folder), genetic_columns_(genetic_columns) {
  episodes_ = open_csv(folder + "/episodes.csv", episodes_header(), append);
  try {
    if (!genetic_columns.empty())
      genetic_ = open_csv(folder + "/genetic.csv", genetic_header(genetic_columns), append);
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
  const std::vector<MetricValue>& row = g.report.row;
  SUPERL_CHECK(row.size() == genetic_columns_.size(), "a metrics row of other columns");
  std::string line = std::to_string(g.episode);
  char buf[64];
  for (size_t i = 0; i < row.size(); ++i) {
    SUPERL_CHECK(row[i].name == genetic_columns_[i], "a metrics row of other columns");
    switch (row[i].format) {
      case MetricValue::Format::kInteger:
        std::snprintf(buf, sizeof buf, "%lld", std::llround(row[i].value));
        break;
      case MetricValue::Format::kFixed3:
        std::snprintf(buf, sizeof buf, "%.3f", row[i].value);
        break;
      case MetricValue::Format::kFitness:
        std::snprintf(buf, sizeof buf, "%s", fitness_text(row[i].value).c_str());
        break;
    }
    line += ",";
    line += buf;
  }
  std::fprintf(genetic_, "%s\n", line.c_str());
  check(genetic_, folder_ + "/genetic.csv");
}

void CsvSink::end() {
  check(episodes_, folder_ + "/episodes.csv");
  if (genetic_) check(genetic_, folder_ + "/genetic.csv");
}

CsvPrefix read_csv_prefix(const std::string& path, const std::string& header, long rows) {
  const std::string text = read_file(path);
  CsvPrefix out;
  const size_t line_end = text.find('\n');
  if (line_end == std::string::npos || text.compare(0, line_end, header) != 0)
    throw Error(path + ": not the CSV this run writes (its first line is not the header '" +
                header + "')");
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
