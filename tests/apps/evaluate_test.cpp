// SPDX-License-Identifier: BSD-3-Clause
// `undergrowth evaluate` (apps/experiments/evaluate.hpp): the statistics over seeds, the quantile
// baselines, the lidar-like sensor model, and the JSON of `evaluate --quick` (written by the ctest
// fixture evaluate.cli_quick, its path in UNDERGROWTH_EVALUATE_JSON).

#include "experiments/evaluate.hpp"

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <catch2/catch.hpp>
#include <yaml-cpp/yaml.h>

#include "experiments/evaluation_targets.hpp"
#include "sim/field_simulator.hpp"
#include "undergrowth/baselines.hpp"
#include "undergrowth/metrics.hpp"
#include "undergrowth/traits/eigen.hpp"

namespace ex = undergrowth::experiments;
namespace sim = undergrowth::sim;

namespace {

/// A run whose every method has RMSE `base` + its index / 1000 (so "mean" < "median" < ...),
/// except the ones overridden after.
ex::RunScore make_run(std::uint64_t seed, double base) {
  ex::RunScore r;
  r.seed = seed;
  double k = 0.0;
  for (const std::string& m : ex::evaluation_methods()) {
    undergrowth::ErrorMetrics e;
    e.mean_error = base - 0.01;
    e.rmse = base + k / 1000.0;
    e.p95_abs_error = 2.0 * base;
    e.cells = 100;
    r.metrics[m] = e;
    k += 1.0;
  }
  r.coverage = {{"proposed", 0.9 + 0.01 * static_cast<double>(seed)}, {"normalised", 1.0}};
  return r;
}

}  // namespace

TEST_CASE("scenario statistics are medians over seeds, ratios to the best baseline") {
  // Three seeds; median's RMSE is 0.050 / 0.030 / 0.040 -> median 0.040; q25's 0.060 / 0.020 /
  // 0.045 -> 0.045: median is the best baseline although q25 wins one seed.
  std::vector<ex::RunScore> runs{make_run(1, 0.1), make_run(2, 0.1), make_run(3, 0.1)};
  const double median_rmse[] = {0.050, 0.030, 0.040};
  const double q25_rmse[] = {0.060, 0.020, 0.045};
  const double proposed_rmse[] = {0.010, 0.030, 0.020};
  const double proposed_me[] = {-0.005, 0.007, 0.001};
  for (std::size_t i = 0; i < 3; ++i) {
    runs[i].metrics["median"].rmse = median_rmse[i];
    runs[i].metrics["q25"].rmse = q25_rmse[i];
    runs[i].metrics["proposed"].rmse = proposed_rmse[i];
    runs[i].metrics["proposed"].mean_error = proposed_me[i];
    runs[i].metrics["normalised"].rmse = 0.039;
  }
  const ex::ScenarioSummary s = ex::summarise_scenario("field", runs);
  CHECK(s.scenario == "field");
  CHECK(s.runs.size() == 3);
  CHECK(s.methods.at("median").rmse == Approx(0.040));
  CHECK(s.methods.at("q25").rmse == Approx(0.045));
  CHECK(s.methods.at("proposed").rmse == Approx(0.020));
  CHECK(s.methods.at("proposed").mean_error == Approx(0.001));  // median of ME, not mean
  CHECK(s.best_baseline == "median");
  CHECK(s.methods.at("median").ratio_to_best_baseline == Approx(1.0));
  CHECK(s.methods.at("proposed").ratio_to_best_baseline == Approx(0.5));
  CHECK(s.methods.at("q25").ratio_to_best_baseline == Approx(0.045 / 0.040));
  // The reference set adds the paper's normalised form, which is better than the median here.
  CHECK(s.best_reference == "normalised");
  CHECK(s.proposed_ratio_to_best_reference == Approx(0.020 / 0.039));
  CHECK(s.coverage.at("proposed") == Approx(0.92));

  SECTION("an even number of seeds takes the mean of the middle two") {
    runs.pop_back();
    const ex::ScenarioSummary two = ex::summarise_scenario("field", runs);
    CHECK(two.methods.at("median").rmse == Approx(0.040));  // (0.050 + 0.030) / 2
    CHECK(two.methods.at("q25").rmse == Approx(0.040));     // (0.060 + 0.020) / 2
    CHECK(two.methods.at("proposed").rmse == Approx(0.020));
  }
  SECTION("a run that lacks a method, or no run at all, is an error") {
    runs[1].metrics.erase("q10");
    CHECK_THROWS_AS(ex::summarise_scenario("field", runs), std::runtime_error);
    CHECK_THROWS_AS(ex::summarise_scenario("field", {}), std::runtime_error);
  }
}

TEST_CASE("the standard matrix is every named scenario but lawn, which runs on request") {
  const std::vector<std::string> matrix = ex::standard_scenarios();
  CHECK(matrix == std::vector<std::string>{"stubble", "bare", "grass", "tussock", "pasture",
                                           "mixed", "slope", "rough"});
  std::vector<std::string> named = sim::scenario_names();
  REQUIRE(named.size() == matrix.size() + 1);
  CHECK(named.back() == "lawn");
  named.pop_back();
  CHECK(named == matrix);
  CHECK_NOTHROW(sim::scenario("lawn").validate());
}

TEST_CASE("evaluate's targets: ratio and error limits by vegetation, calibration bands") {
  ex::ScenarioSummary s;
  s.scenario = "field";
  s.methods["proposed"] = {-0.004, 0.020, 0.040, 0.0};
  s.methods["median"] = {0.001, 0.030, 0.060, 0.0};
  s.proposed_ratio_to_best_reference = 0.79;
  s.coverage = {{"proposed", 0.95}, {"normalised", 1.0}};
  s.calibration["measured"] = {5000, 0.955, 0.67};
  s.calibration["bridged"] = {29, 0.5, 2.0};  // too few cells to judge
  const auto find = [](const std::vector<ex::TargetCheck>& all, const std::string& target) {
    for (const ex::TargetCheck& t : all) {
      if (t.target == target) return t;
    }
    FAIL("no target " << target);
    return ex::TargetCheck{};
  };

  SECTION("vegetated: 0.8x the best reference and |ME| <= 15 mm") {
    std::vector<ex::TargetCheck> t = ex::check_targets(s);
    REQUIRE(t.size() == 7);
    CHECK(t.front().scenario == "field");
    CHECK(find(t, "RMSE / best of baselines and normalised").met);
    CHECK(find(t, "|ME| [mm]").value == Approx(4.0));
    CHECK(find(t, "|ME| [mm]").met);
    CHECK(find(t, "observed truth cells with an estimate").met);  // the bound itself
    CHECK(find(t, "measured cells: errors within +-2 std").met);
    CHECK(find(t, "measured cells: median |error| / std").met);
    const ex::TargetCheck bridged = find(t, "bridged cells: errors within +-2 std");
    CHECK_FALSE(bridged.measurable);
    CHECK_FALSE(bridged.met);
    CHECK(std::isnan(bridged.value));
    s.proposed_ratio_to_best_reference = 0.81;
    s.methods["proposed"].mean_error = 0.016;
    s.coverage["proposed"] = 0.949;
    s.calibration["measured"] = {5000, 0.975, 0.45};
    s.calibration["bridged"] = {30, 0.93, 0.7};
    t = ex::check_targets(s);
    CHECK_FALSE(find(t, "RMSE / best of baselines and normalised").met);
    CHECK_FALSE(find(t, "|ME| [mm]").met);
    CHECK_FALSE(find(t, "observed truth cells with an estimate").met);
    CHECK_FALSE(find(t, "measured cells: errors within +-2 std").met);  // too wide a std
    CHECK_FALSE(find(t, "measured cells: median |error| / std").met);
    CHECK(find(t, "bridged cells: errors within +-2 std").measurable);
    CHECK(find(t, "bridged cells: errors within +-2 std").met);
    CHECK(find(t, "bridged cells: median |error| / std").met);
  }
  SECTION("bare ground: the per-cell median's RMSE and |ME| <= 3 mm") {
    s.vegetated = false;
    std::vector<ex::TargetCheck> t = ex::check_targets(s);
    CHECK(find(t, "RMSE / median's").value == Approx(0.020 / 0.030));
    CHECK(find(t, "RMSE / median's").met);
    CHECK_FALSE(find(t, "|ME| [mm]").met);  // 4 mm
    s.methods["proposed"].rmse = 0.031;
    s.methods["proposed"].mean_error = 0.003;
    t = ex::check_targets(s);
    CHECK_FALSE(find(t, "RMSE / median's").met);
    CHECK(find(t, "|ME| [mm]").met);
  }
}

TEST_CASE("the quantile baselines are NumPy's linear percentiles of each cell's heights") {
  const undergrowth::GridGeometry g{Eigen::Vector2d(0.0, 0.0), 1.0, 5, 1};
  undergrowth::BaselineAccumulator acc(g);
  std::mt19937 rng(7);
  std::normal_distribution<double> height(0.0, 0.1);
  std::vector<std::vector<double>> cells(5);
  const std::size_t counts[] = {1, 2, 3, 10, 101};  // cell 0: one point; 1: even; ...
  std::vector<Eigen::Vector3d> points;
  for (int c = 0; c < 5; ++c) {
    for (std::size_t k = 0; k < counts[c]; ++k) {
      const auto z = static_cast<float>(height(rng));
      points.emplace_back(0.5 + c, 0.5, static_cast<double>(z));
      cells[static_cast<std::size_t>(c)].push_back(static_cast<double>(z));
    }
  }
  acc.insert(points);
  const undergrowth::BaselineMaps maps = acc.maps();
  for (std::size_t c = 0; c < 5; ++c) {
    INFO("cell " << c);
    const double q10 = undergrowth::percentile(cells[c], 10.0);
    const double q25 = undergrowth::percentile(cells[c], 25.0);
    CHECK(static_cast<double>(maps.q10.data[c]) == Approx(q10).margin(1e-7));
    CHECK(static_cast<double>(maps.q25.data[c]) == Approx(q25).margin(1e-7));
    CHECK(maps.minimum.data[c] <= maps.q10.data[c]);
    CHECK(maps.q10.data[c] <= maps.q25.data[c]);
    CHECK(maps.q25.data[c] <= maps.median.data[c]);
  }
  // Cells without observations stay unknown.
  undergrowth::BaselineAccumulator empty(g);
  CHECK(std::isnan(empty.maps().q10.data[0]));
  CHECK(std::isnan(empty.maps().q25.data[4]));
}

TEST_CASE("evaluate --quick writes every scenario and method, finite", "[quick_json]") {
  const char* path = std::getenv("UNDERGROWTH_EVALUATE_JSON");
  REQUIRE(path != nullptr);
  const YAML::Node doc = YAML::LoadFile(path);  // JSON is YAML
  const ex::EvaluationOptions quick = ex::quick_options();
  REQUIRE(doc["seeds"].size() == quick.seeds.size());
  REQUIRE(doc["scenarios"].size() == quick.scenarios.size());
  const bool default_is_normalised = doc["default_is_normalised"].as<bool>();
  CHECK((doc["default_weighting"].as<std::string>() == "normalised") == default_is_normalised);
  for (std::size_t k = 0; k < quick.scenarios.size(); ++k) {
    const YAML::Node s = doc["scenarios"][k];
    INFO("scenario " << quick.scenarios[k]);
    CHECK(s["name"].as<std::string>() == quick.scenarios[k]);
    const std::string best = s["best_baseline"].as<std::string>();
    CHECK(s["methods"][best]["ratio_to_best_baseline"].as<double>() == Approx(1.0));
    for (const std::string& m : ex::evaluation_methods()) {
      INFO("method " << m);
      REQUIRE(s["methods"][m]);
      for (const char* field : {"me_mm", "rmse_mm", "p95_mm", "ratio_to_best_baseline"}) {
        CHECK(std::isfinite(s["methods"][m][field].as<double>()));
      }
      CHECK(s["methods"][m]["rmse_mm"].as<double>() > 0.0);
      // RMSE >= |ME| for any error set.
      CHECK(s["methods"][m]["rmse_mm"].as<double>() >=
            std::abs(s["methods"][m]["me_mm"].as<double>()) - 1e-9);
    }
    for (const std::string& m : ex::evaluation_baselines()) {
      CHECK(s["methods"][m]["ratio_to_best_baseline"].as<double>() >= 1.0 - 1e-12);
    }
    for (const std::string& e : ex::evaluation_estimators()) {
      const double c = s["coverage"][e].as<double>();
      CHECK(c >= 0.0);
      CHECK(c <= 1.0);
    }
    // The std's calibration on the measured cells (every scenario has them).
    const YAML::Node cal = s["calibration"]["measured"];
    REQUIRE(cal);
    CHECK(cal["cells"].as<std::size_t>() > 1000);
    CHECK(cal["within_2std"].as<double>() >= 0.0);
    CHECK(cal["within_2std"].as<double>() <= 1.0);
    CHECK(cal["median_abs_error_over_std"].as<double>() > 0.0);
    // The targets: the bare field is judged against the median, the others the reference set;
    // the first target's value is that ratio.
    const bool vegetated = s["vegetated"].as<bool>();
    CHECK(vegetated == (quick.scenarios[k] != "bare"));
    REQUIRE(s["targets"].size() == 7);
    const YAML::Node ratio = s["targets"][0];
    CHECK(ratio["target"].as<std::string>() ==
          (vegetated ? "RMSE / best of baselines and normalised" : "RMSE / median's"));
    const double expected = vegetated ? s["proposed_ratio_to_best_reference"].as<double>()
                                      : s["methods"]["proposed"]["rmse_mm"].as<double>() /
                                            s["methods"]["median"]["rmse_mm"].as<double>();
    CHECK(ratio["value"].as<double>() == Approx(expected));
    CHECK(ratio["met"].as<bool>() == (expected <= ratio["high"].as<double>()));
    REQUIRE(s["runs"].size() == quick.seeds.size());
    for (const YAML::Node& r : s["runs"]) {
      INFO("seed " << r["seed"].as<std::uint64_t>());
      CHECK(r["cells"].as<std::size_t>() > 1000);
      CHECK(r["frames"].as<long>() == quick.max_frames);
      const YAML::Node m = r["methods"];
      // Same cells, and minimum <= q10 <= q25 <= median in every cell: so are their mean errors.
      CHECK(m["minimum"]["me_mm"].as<double>() <= m["q10"]["me_mm"].as<double>() + 1e-6);
      CHECK(m["q10"]["me_mm"].as<double>() <= m["q25"]["me_mm"].as<double>() + 1e-6);
      CHECK(m["q25"]["me_mm"].as<double>() <= m["median"]["me_mm"].as<double>() + 1e-6);
      if (default_is_normalised) {  // the same configuration and seed: the same map
        for (const char* field : {"me_mm", "rmse_mm", "p95_mm"}) {
          CHECK(m["proposed"][field].as<double>() == m["normalised"][field].as<double>());
        }
      }
    }
  }
}

namespace {

// A small field (8 m x 8 m tabulated) of the named scenario with the lidar-like sensor.
sim::ScenarioParams lidar_params(const std::string& name) {
  sim::ScenarioParams p = sim::scenario(name);
  p.sensor = sim::SensorModel::kLidar;
  p.extent = Eigen::AlignedBox2d(Eigen::Vector2d(-1.0, -4.0), Eigen::Vector2d(15.0, 4.0));
  p.camera.ray_step = 8;
  return p;
}

}  // namespace

TEST_CASE("the lidar-like sensor: independent range noise, no streaks, returns through stalks",
          "[sim]") {
  SECTION("bare ground: every return is the ground, range error unbiased with range_sigma") {
    sim::ScenarioParams p = lidar_params("bare");
    const sim::Field f(p, 5);
    const Eigen::Isometry3d T = f.settle_vehicle(0.0, 0.0, 0.0) * f.T_base_sensor();
    const std::vector<sim::SensedPoint> pts = f.sense_detailed(T, 11);
    REQUIRE(pts.size() > 2000);
    double sum = 0.0;
    double sum_sq = 0.0;
    for (const sim::SensedPoint& sp : pts) {
      CHECK(sp.kind == sim::SurfaceKind::kGround);
      CHECK_FALSE(sp.mismatched);
      // Along the beam: the measured point is on the truth's ray.
      CHECK(sp.sensor.normalized().dot(sp.truth.normalized()) == Approx(1.0).margin(1e-9));
      const double e = sp.sensor.norm() - sp.truth.norm();
      sum += e;
      sum_sq += e * e;
    }
    const auto n = static_cast<double>(pts.size());
    const double sd = std::sqrt(sum_sq / n - (sum / n) * (sum / n));
    CHECK(std::abs(sum / n) < 0.002);
    CHECK(sd == Approx(p.lidar.range_sigma).epsilon(0.1));
  }
  SECTION("dense pasture: penetration brings returns from below the first stalk") {
    const auto ground_share = [](double penetration) {
      sim::ScenarioParams p = lidar_params("pasture");
      p.lidar.canopy_penetration = penetration;
      const sim::Field f(p, 5);
      const Eigen::Isometry3d T = f.settle_vehicle(0.0, 0.0, 0.0) * f.T_base_sensor();
      const std::vector<sim::SensedPoint> pts = f.sense_detailed(T, 11);
      std::size_t ground = 0;
      for (const sim::SensedPoint& sp : pts) ground += sp.kind == sim::SurfaceKind::kGround;
      return static_cast<double>(ground) / static_cast<double>(pts.size());
    };
    const double opaque = ground_share(0.0);
    const double porous = ground_share(0.9);
    INFO("ground share: opaque " << opaque << ", porous " << porous);
    CHECK(porous > opaque + 0.05);  // measured: 0.018 and 0.233
  }
}
