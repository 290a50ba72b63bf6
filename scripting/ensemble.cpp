#include "scripting/ensemble.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <thread>

#include "engine/core/types.hpp"
#include "engine/io/hdf5.hpp"

namespace lpm::scripting {

std::vector<long long> parse_seeds(const std::string& text) {
  std::vector<long long> seeds;
  std::size_t start = 0;
  auto number = [&](const std::string& s) {
    std::size_t used = 0;
    long long v = -1;
    try {
      v = std::stoll(s, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    LPM_REQUIRE(used == s.size() && !s.empty() && v >= 0, "seeds=", text,
                ": seeds are whole numbers >= 0, as 1-16, 7 or 1,4,9");
    return v;
  };
  while (start <= text.size()) {
    const std::size_t comma = std::min(text.find(',', start), text.size());
    const std::string part = text.substr(start, comma - start);
    const std::size_t dash = part.find('-');
    if (dash == std::string::npos) {
      seeds.push_back(number(part));
    } else {
      const long long a = number(part.substr(0, dash)), b = number(part.substr(dash + 1));
      LPM_REQUIRE(b >= a && b - a < 100000, "seeds=", text,
                  ": a range A-B needs A <= B (and "
                  "fewer than 100000 seeds)");
      for (long long s = a; s <= b; ++s) seeds.push_back(s);
    }
    start = comma + 1;
  }
  LPM_REQUIRE(!seeds.empty(), "seeds= names no seed");
  std::vector<long long> sorted = seeds;
  std::sort(sorted.begin(), sorted.end());
  LPM_REQUIRE(std::adjacent_find(sorted.begin(), sorted.end()) == sorted.end(), "seeds=", text,
              " names a seed twice (each run would write the same file)");
  return seeds;
}

namespace {
// Student's t at 0.975 for n - 1 degrees of freedom (a table, then the normal 1.96 + a
// correction in 1/df accurate to 1e-3 beyond 30).
double t975(int df) {
  static const double table[] = {12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306,
                                 2.262,  2.228, 2.201, 2.179, 2.160, 2.145, 2.131, 2.120,
                                 2.110,  2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
                                 2.060,  2.056, 2.052, 2.048, 2.045, 2.042};
  if (df < 1) return std::numeric_limits<double>::quiet_NaN();
  if (df <= 30) return table[df - 1];
  return 1.959964 + 2.37 / df;
}
}  // namespace

EnsembleStatistics statistics_of(const std::vector<double>& values) {
  EnsembleStatistics s;
  double sum = 0;
  for (double v : values)
    if (std::isfinite(v)) {
      sum += v;
      ++s.count;
    }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (s.count == 0) return {0, nan, nan, nan, nan};
  s.mean = sum / s.count;
  double ss = 0;
  for (double v : values)
    if (std::isfinite(v)) ss += (v - s.mean) * (v - s.mean);
  s.std = s.count > 1 ? std::sqrt(ss / (s.count - 1)) : nan;
  const double half = s.count > 1 ? t975(s.count - 1) * s.std / std::sqrt(double(s.count)) : nan;
  s.ci95_low = s.mean - half;
  s.ci95_high = s.mean + half;
  return s;
}

namespace {

struct Job {
  long long seed = 0;
  pid_t pid = -1;
  int status = -1;
};

std::string run_file(const EnsembleOptions& o, long long seed) {
  return o.directory + "/seed_" + std::to_string(seed) + ".h5";
}

pid_t launch(const EnsembleOptions& o, long long seed, int threads) {
  std::vector<std::string> args = {"lpm",
                                   "--quiet",
                                   "--threads",
                                   std::to_string(threads),
                                   "run",
                                   o.script,
                                   "seed=" + std::to_string(seed),
                                   "out=" + run_file(o, seed)};
  for (const auto& p : o.parameters) args.push_back(p);
  const std::string log = o.directory + "/seed_" + std::to_string(seed) + ".log";
  const pid_t pid = fork();
  LPM_REQUIRE(pid >= 0, "ensemble: cannot start a run (fork failed)");
  if (pid == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      dup2(fd, STDOUT_FILENO);
      dup2(fd, STDERR_FILENO);
      close(fd);
    }
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv("/proc/self/exe", argv.data());
    _exit(127);
  }
  return pid;
}

// The double attributes of a run file's /summary.
std::map<std::string, double> read_summary(const std::string& path) {
  std::map<std::string, double> out;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return out;
  h5::ErrorSilencer silencer;
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) return out;
  const hid_t group = H5Gopen2(file, "summary", H5P_DEFAULT);
  if (group >= 0) {
    std::vector<std::string> names;
    hsize_t at = 0;
    H5Aiterate2(
        group, H5_INDEX_NAME, H5_ITER_INC, &at,
        [](hid_t, const char* name, const H5A_info_t*, void* data) -> herr_t {
          static_cast<std::vector<std::string>*>(data)->emplace_back(name);
          return 0;
        },
        &names);
    for (const std::string& name : names) {
      const hid_t attr = H5Aopen(group, name.c_str(), H5P_DEFAULT);
      if (attr < 0) continue;
      const hid_t type = H5Aget_type(attr);
      const hid_t space = H5Aget_space(attr);
      if ((H5Tget_class(type) == H5T_FLOAT || H5Tget_class(type) == H5T_INTEGER) &&
          H5Sget_simple_extent_npoints(space) == 1) {
        double v = std::numeric_limits<double>::quiet_NaN();
        if (H5Aread(attr, H5T_NATIVE_DOUBLE, &v) >= 0) out[name] = v;
      }
      H5Sclose(space);
      H5Tclose(type);
      H5Aclose(attr);
    }
    H5Gclose(group);
  }
  H5Fclose(file);
  return out;
}

void write_outputs(const EnsembleOptions& o, const std::vector<Job>& jobs,
                   const std::vector<std::map<std::string, double>>& summaries) {
  std::vector<std::string> keys;
  for (const auto& s : summaries)
    for (const auto& [k, v] : s)
      if (std::find(keys.begin(), keys.end(), k) == keys.end()) keys.push_back(k);
  std::sort(keys.begin(), keys.end());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto value = [&](std::size_t run, const std::string& key) {
    const auto it = summaries[run].find(key);
    return it == summaries[run].end() ? nan : it->second;
  };
  // The CSV: one row per run, then one per statistic.
  {
    std::ofstream csv(o.directory + "/ensemble.csv");
    LPM_REQUIRE(csv.good(), "ensemble: cannot write ", o.directory, "/ensemble.csv");
    csv.precision(17);
    csv << "seed,exit_status";
    for (const auto& k : keys) csv << "," << k;
    csv << "\n";
    for (std::size_t r = 0; r < jobs.size(); ++r) {
      csv << jobs[r].seed << "," << jobs[r].status;
      for (const auto& k : keys) csv << "," << value(r, k);
      csv << "\n";
    }
    const char* names[] = {"count", "mean", "std", "ci95_low", "ci95_high"};
    for (int row = 0; row < 5; ++row) {
      csv << names[row] << ",";
      for (const auto& k : keys) {
        std::vector<double> v;
        for (std::size_t r = 0; r < jobs.size(); ++r) v.push_back(value(r, k));
        const EnsembleStatistics s = statistics_of(v);
        const double x[] = {double(s.count), s.mean, s.std, s.ci95_low, s.ci95_high};
        csv << "," << x[row];
      }
      csv << "\n";
    }
  }
  // The HDF5 file: /seeds, /exit_status, /values/<key> (one per run) with its statistics as
  // attributes.
  const std::string path = o.directory + "/ensemble.h5";
  const std::string where = "ensemble file '" + path + "'";
  h5::ErrorSilencer silencer;
  h5::Handle file = h5::checked(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT),
                                H5Fclose, where, "cannot create the file");
  std::vector<double> seeds, status;
  for (const auto& j : jobs) {
    seeds.push_back(double(j.seed));
    status.push_back(double(j.status));
  }
  const Index n = static_cast<Index>(jobs.size());
  h5::write_matrix(file.get(), "seeds", seeds.data(), n, 1, where);
  h5::write_matrix(file.get(), "exit_status", status.data(), n, 1, where);
  h5::write_attribute(file.get(), "script", o.script, where);
  std::string params;
  for (const auto& p : o.parameters) params += (params.empty() ? "" : " ") + p;
  h5::write_attribute(file.get(), "parameters", params, where);
  h5::write_attribute(file.get(), "format", std::string("lpm-ensemble"), where);
  h5::Handle values = h5::create_group(file.get(), "values", where);
  for (const auto& k : keys) {
    std::vector<double> v;
    for (std::size_t r = 0; r < jobs.size(); ++r) v.push_back(value(r, k));
    h5::write_matrix(values.get(), k, v.data(), n, 1, where);
    h5::Handle set = h5::checked(H5Dopen2(values.get(), k.c_str(), H5P_DEFAULT), H5Dclose, where,
                                 "cannot reopen /values/" + k);
    const EnsembleStatistics s = statistics_of(v);
    h5::write_attribute(set.get(), "count", std::int64_t(s.count), where);
    h5::write_attribute(set.get(), "mean", s.mean, where);
    h5::write_attribute(set.get(), "std", s.std, where);
    h5::write_attribute(set.get(), "ci95_low", s.ci95_low, where);
    h5::write_attribute(set.get(), "ci95_high", s.ci95_high, where);
  }
}

// The box plots, by tools/plot_ensemble.py (matplotlib) when it and /usr/bin/python3 are
// there: the source tree's (a build) or the installed copy.
void plot(const EnsembleOptions& o) {
  const std::vector<std::string> candidates = {LPM_ENSEMBLE_PLOT_SOURCE,
                                               LPM_ENSEMBLE_PLOT_INSTALLED};
  std::error_code ec;
  for (const auto& script : candidates) {
    if (!std::filesystem::is_regular_file(script, ec)) continue;
    if (!std::filesystem::exists("/usr/bin/python3", ec)) break;
    const std::string command = "/usr/bin/python3 '" + script + "' '" + o.directory +
                                "/ensemble.h5' > '" + o.directory + "/plot.log' 2>&1";
    if (std::system(command.c_str()) == 0)
      std::printf("ensemble: %s/ensemble.png\n", o.directory.c_str());
    else
      std::printf("ensemble: no plot (%s/plot.log says why)\n", o.directory.c_str());
    return;
  }
  std::printf("ensemble: no plot (tools/plot_ensemble.py or /usr/bin/python3 not found)\n");
}

}  // namespace

int run_ensemble(const EnsembleOptions& o) {
  std::error_code ec;
  std::filesystem::create_directories(o.directory, ec);
  LPM_REQUIRE(!ec, "ensemble: cannot create the directory '", o.directory, "': ", ec.message());
  const int cores = std::max(1u, std::thread::hardware_concurrency());
  const int threads = o.threads > 0 ? o.threads : std::max(1, cores / std::max(1, o.jobs));
  std::vector<Job> jobs;
  for (long long s : o.seeds) jobs.push_back({s, -1, -1});
  std::size_t next = 0, running = 0, done = 0;
  while (done < jobs.size()) {
    while (running < static_cast<std::size_t>(std::max(1, o.jobs)) && next < jobs.size()) {
      jobs[next].pid = launch(o, jobs[next].seed, threads);
      ++next;
      ++running;
    }
    int status = 0;
    const pid_t pid = wait(&status);
    if (pid < 0) break;
    for (auto& j : jobs)
      if (j.pid == pid) {
        j.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        std::printf("ensemble: seed %lld %s (%s)\n", j.seed, j.status == 0 ? "done" : "FAILED",
                    run_file(o, j.seed).c_str());
        std::fflush(stdout);
      }
    --running;
    ++done;
  }
  std::vector<std::map<std::string, double>> summaries;
  int failed = 0;
  for (const auto& j : jobs) {
    summaries.push_back(j.status == 0 ? read_summary(run_file(o, j.seed))
                                      : std::map<std::string, double>{});
    failed += j.status != 0;
  }
  write_outputs(o, jobs, summaries);
  std::printf("ensemble: %zu runs, %d failed; %s/ensemble.h5, %s/ensemble.csv\n", jobs.size(),
              failed, o.directory.c_str(), o.directory.c_str());
  plot(o);
  return failed ? 1 : 0;
}

}  // namespace lpm::scripting
