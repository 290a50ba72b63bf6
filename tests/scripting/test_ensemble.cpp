// lpm ensemble (docs/ensembles.md): the seeds' parsing, the statistics against hand values,
// and a reduced ensemble of 3 seeds whose files hold each run's summary and their statistics.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "scripting/ensemble.hpp"
#include "support.hpp"

using namespace lpm;
using namespace lpm::test;

TEST_SUITE("ensemble") {
  TEST_CASE("seeds= ranges and lists") {
    CHECK(scripting::parse_seeds("1-4") == std::vector<long long>{1, 2, 3, 4});
    CHECK(scripting::parse_seeds("7") == std::vector<long long>{7});
    CHECK(scripting::parse_seeds("1-2,9") == std::vector<long long>{1, 2, 9});
    CHECK_THROWS_WITH(scripting::parse_seeds("4-1"), doctest::Contains("A <= B"));
    CHECK_THROWS_WITH(scripting::parse_seeds("1,1"), doctest::Contains("twice"));
    CHECK_THROWS_WITH(scripting::parse_seeds("x"), doctest::Contains("whole numbers"));
  }

  TEST_CASE("statistics: mean, sample standard deviation, Student's 95% interval") {
    // {1, 2, 3, 4}: mean 2.5, s = sqrt(5/3), t(0.975, 3) = 3.182 (tables of Student's t).
    const auto s = scripting::statistics_of({1, 2, 3, 4, std::nan("")});
    CHECK(s.count == 4);
    CHECK(s.mean == doctest::Approx(2.5));
    CHECK(s.std == doctest::Approx(std::sqrt(5.0 / 3)));
    CHECK(s.ci95_high - s.mean == doctest::Approx(3.182 * std::sqrt(5.0 / 3) / 2).epsilon(1e-12));
  }

  TEST_CASE("a reduced ensemble of 3 seeds: each run's summary and their statistics") {
    namespace fs = std::filesystem;
    TempDir work;
    const std::string dir = work / "ens";
    const std::string dir_arg = std::string("dir=").append(dir);
    const Child c = run_lpm({"ensemble", data_file("ensemble_bar.lua"), "seeds=1-3", dir_arg});
    INFO(c.out, c.err);
    REQUIRE(c.status == 0);
    for (int s = 1; s <= 3; ++s) CHECK(fs::exists(dir + "/seed_" + std::to_string(s) + ".h5"));
    std::ifstream csv(dir + "/ensemble.csv");
    std::string header, line;
    std::getline(csv, header);
    CHECK(header == "seed,exit_status,mean_strength,weakest");
    std::vector<double> weakest;
    for (int s = 1; s <= 3; ++s) {
      std::getline(csv, line);
      std::stringstream row(line);
      std::string seed, status, mean, weak;
      std::getline(row, seed, ',');
      std::getline(row, status, ',');
      std::getline(row, mean, ',');
      std::getline(row, weak, ',');
      CHECK(seed == std::to_string(s));
      CHECK(status == "0");
      weakest.push_back(std::stod(weak));
    }
    // Another seed, another field: the weakest particle differs.
    CHECK(weakest[0] != weakest[1]);
    CHECK(weakest[1] != weakest[2]);
    std::getline(csv, line);
    CHECK(line.rfind("count,,3,3", 0) == 0);
    std::getline(csv, line);  // mean,,<mean_strength>,<weakest>
    const double mean = std::stod(line.substr(line.rfind(',') + 1));
    CHECK(mean == doctest::Approx((weakest[0] + weakest[1] + weakest[2]) / 3).epsilon(1e-14));
    CHECK(fs::exists(dir + "/ensemble.h5"));
    // A run that fails makes the ensemble's status 1, and the others still count.
    const Child bad = run_lpm(
        {"ensemble", data_file("ensemble_bar.lua"), "seeds=1", dir_arg, "no_such_parameter=1"});
    CHECK(bad.status == 1);
    const Child usage = run_lpm({"ensemble", data_file("ensemble_bar.lua"), dir_arg});
    CHECK(usage.status == 2);
    CHECK(contains(usage.err, "seeds="));
  }

}  // TEST_SUITE
