// episodes.csv and genetic.csv of a run folder, one row per episode / evaluation, flushed as
// written so that an interrupted run keeps every finished row
#pragma once
#include <cstdio>
#include <string>
#include <vector>

#include "run/metrics.h"

namespace superl {

class CsvSink : public MetricsSink {
 public:
  // genetic_columns: the population strategy's metrics row (PopulationStrategy::columns()),
  // empty for a run without one (no genetic.csv); append: go on writing existing files (cut
  // back to a checkpoint by truncate_csv), no header
  CsvSink(const std::string& folder, const std::vector<std::string>& genetic_columns,
          bool append = false);
  ~CsvSink() override;
  // fsyncs both files, so that every row written survives a power loss (before a checkpoint)
  void sync();
  void episode(const EpisodeRecord& e) override;
  void genetic(const GeneticRecord& g) override;
  void end() override;

  static const char* episodes_header();
  // "episode," then the strategy's columns
  static std::string genetic_header(const std::vector<std::string>& columns);

 private:
  std::FILE* episodes_ = nullptr;
  std::FILE* genetic_ = nullptr;
  std::string folder_;
  std::vector<std::string> genetic_columns_;
};

// the first `rows` complete rows of the CSV at `path` (the count a checkpoint recorded), and the
// bytes they end at, header included. Throws superl::Error naming the file when its first line is
// not `header` or it has fewer rows.
struct CsvPrefix {
  std::vector<std::string> rows;
  long bytes = 0;
};
CsvPrefix read_csv_prefix(const std::string& path, const std::string& header, long rows);

}  // namespace superl
