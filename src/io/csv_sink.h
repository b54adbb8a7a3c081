// episodes.csv and genetic.csv of a run folder, one row per episode / evaluation, flushed as
// written so that an interrupted run keeps every finished row
#pragma once
#include <cstdio>
#include <string>

#include "run/metrics.h"

namespace superl {

class CsvSink : public MetricsSink {
 public:
  CsvSink(const std::string& folder, bool genetic);
  ~CsvSink() override;
  void episode(const EpisodeRecord& e) override;
  void genetic(const GeneticRecord& g) override;
  void end() override;

  static const char* episodes_header();
  static const char* genetic_header();

 private:
  std::FILE* episodes_ = nullptr;
  std::FILE* genetic_ = nullptr;
  std::string folder_;
};

}  // namespace superl
