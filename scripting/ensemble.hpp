// `lpm ensemble CASE.lua seeds=A-B [--jobs N] [name=value ...]`: a case run over seeds, each
// run its own process and file, the runs' summary values gathered with their statistics
// (docs/ensembles.md).
#pragma once
#include <string>
#include <vector>

namespace lpm::scripting {

struct EnsembleOptions {
  std::string script;
  std::vector<long long> seeds;
  std::vector<std::string> parameters;  // passed to every run as given
  std::string directory = "ensemble";   // runs, logs and the ensemble's files
  int jobs = 1;
  int threads = 0;  // per run; 0: the cores shared among the jobs
};

// "1-16", "3", "1,4,9" or a mix ("1-3,7"): the seeds, in order; throws lpm::Error otherwise.
std::vector<long long> parse_seeds(const std::string& text);
// Runs every seed (at most `jobs` at a time), then writes DIR/ensemble.h5 and
// DIR/ensemble.csv (and DIR/ensemble.png when /usr/bin/python3 has matplotlib). Returns the
// exit status: 0 when every run succeeded, 1 otherwise.
int run_ensemble(const EnsembleOptions& options);

// The statistics of one summary value over the runs that have it: mean, sample standard
// deviation and the 95% interval of the mean, mean -+ t(0.975, n - 1) s / sqrt(n).
struct EnsembleStatistics {
  int count = 0;
  double mean = 0, std = 0, ci95_low = 0, ci95_high = 0;
};
EnsembleStatistics statistics_of(const std::vector<double>& values);

}  // namespace lpm::scripting
