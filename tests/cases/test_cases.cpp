// The benchmark cases of cases/ run through the lpm executable, their /summary read back and
// compared with stored values: a change that moves a result fails here.
//
// Suite "cases" (label unit, in CI): reduced runs, coarse spacing and/or short times, ~30 s
// in all. Suite "cases_full" (label verification, not in CI): the paper's particle sizes, the
// runs of docs/validation.md, ~25 min.
//
// The stored values are what these runs gave (1 and 2 threads print identical summaries to
// 14 digits). Tolerance: 1e-6 relative (absolute for quantities that are ~0 by symmetry).
// Crack growth is a threshold process (D >= 0.95 decides the tip), so round-off changes of
// ~1e-15 from a reordered sum can grow over thousands of steps; 1e-6 leaves room for that and
// is far below any change of physics or of a case's set-up, which moves these numbers by
// percent. When a change moves them on purpose, the failure message prints the new value:
// update the table and say why in the commit.
//
// These are regression values, not validation: the comparison with the references and
// bands is docs/validation.md (tools/validation.py). Where a stored value misses a band
// (the Kalthoff-Winkler angle, for one), that is the model's current result, reported there.
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "../scripting/h5_reader.hpp"
#include "../scripting/support.hpp"

using namespace lpm::test;

namespace {

struct Number {
  const char* key;
  double value;
  double abs_tol = 0.0;  // used instead of the relative tolerance when > 0
};
struct Text {
  const char* key;
  const char* value;
};

constexpr double kRelTol = 1e-6;

// Runs `lpm run cases/<script> params... out=...` in a temporary directory and checks the
// summary.
void check_case(const std::string& script, const std::vector<std::string>& params,
                const std::vector<Number>& numbers, const std::vector<Text>& texts = {}) {
  TempDir dir;
  std::vector<std::string> args{"--quiet", "run", std::string(LPM_SOURCE_DIR) + "/cases/" + script};
  for (const auto& p : params) args.push_back(p);
  args.push_back("out=" + (dir / "case.h5"));
  const Child run = run_lpm(args, "", dir.path().string());
  INFO(script << " " << [&] { std::string s; for (auto& p : params) s += p + " "; return s; }());
  REQUIRE_MESSAGE(run.status == 0, run.err);
  const Reader file(dir / "case.h5");
  for (const Number& n : numbers) {
    const double got = file.attribute("/summary", n.key);
    INFO(n.key << " = " << std::to_string(got) << " (" << got << "), stored " << n.value);
    if (std::isnan(n.value)) {
      CHECK(std::isnan(got));
    } else if (n.abs_tol > 0) {
      CHECK(std::abs(got - n.value) <= n.abs_tol);
    } else {
      CHECK(std::abs(got - n.value) <= kRelTol * std::abs(n.value));
    }
  }
  for (const Text& t : texts) CHECK(file.text_attribute("/summary", t.key) == t.value);
}

const double kNaN = std::nan("");

}  // namespace

TEST_SUITE("cases") {
  // Dp = 1 mm, 90 µs. The cracks leave the notch tips (initiation ~27 µs) and are mirror
  // images about y = 100 mm to round-off (the symmetry error is a symmetry check: absolute).
  TEST_CASE("kalthoff_winkler reduced") {
    check_case("kalthoff_winkler.lua", {"dp=1e-3", "t_end=90e-6"},
               {{"crack_angle_deg", 92.910837826168},
                {"dissipated_energy_per_crack", 898.06060230976},
                {"initiation_time", 2.7404187156057e-05},
                {"max_tip_speed", 1277.1770897888},
                {"symmetry_error", 0.0, 1e-10}});
  }

  // The case's default (Dp = 0.5 mm, 80 µs): the crack branches at x = 68 mm.
  TEST_CASE("crack_branching default") {
    check_case("crack_branching.lua", {},
               {{"branched", 1},
                {"branching_time", 5.4763984515373e-05},
                {"branching_x", 0.06825},
                {"branch_angle_deg", 17.590349680621},
                {"max_tip_speed", 1995.7054963589},
                {"dissipated_energy", 0.16627386360738},
                {"symmetry_error", 0.208146862441}});
  }

  // Dp = 2 mm: a crack from the notch at gamma = 0.5, from the midspan at gamma = 0.875.
  TEST_CASE("john_shah reduced, notch crack") {
    check_case("john_shah.lua", {"dp=2e-3", "gamma=0.5", "t_end=1500e-6"},
               {{"crack_angle_deg", 17.405145054096}, {"peak_force", 155693.88344566},
                {"peak_force_thickness", 7909.2492790393}},
               {{"crack_origin", "notch"}});
  }
  TEST_CASE("john_shah reduced, midspan crack") {
    check_case("john_shah.lua", {"dp=2e-3", "gamma=0.875", "t_end=2500e-6"},
               {{"crack_angle_deg", kNaN}, {"peak_force", 191217.93422914},
                {"midspan_crack_length", 0.22230782408089}},
               {{"crack_origin", "midspan"}});
  }

  // The paper's Dp = 2 mm in plane stress: one crack at 0.304 m/s, branching at 3.993 m/s;
  // 3D at Dp = 4 mm branches too.
  TEST_CASE("compact_tension plane stress, low rate") {
    check_case("compact_tension.lua", {"U=0.304"},
               {{"branched", 0},
                {"branching_time", kNaN},
                {"initiation_time", 0.00033891308257782},
                {"max_tip_speed", 885.89085353783},
                {"peak_reaction", 1356.9486067932},
                {"peak_load_force", 2182.3461446416}});
  }
  TEST_CASE("compact_tension plane stress, high rate") {
    check_case("compact_tension.lua", {"U=3.993"},
               {{"branched", 1},
                {"branching_time", 0.00019505788925342},
                {"branching_radius", 0.03},
                {"max_tip_speed", 4354.1029053776},
                {"peak_reaction", 1764.1591068284},
                {"peak_load_force", 15040.781226402}});
  }
  TEST_CASE("compact_tension 3d reduced") {
    check_case("compact_tension.lua", {"dp=4e-3", "model=3d"},
               {{"branched", 1},
                {"branching_time", 0.00045672091142265},
                {"max_tip_speed", 4321.288564064},
                {"peak_reaction", 1379.043168652},
                {"peak_load_force", 13357.967837862}});
  }
}
