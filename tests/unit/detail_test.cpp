// SPDX-License-Identifier: BSD-3-Clause
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <catch2/catch.hpp>

#include "support/ground_grid_helpers.hpp"
#include "undergrowth/detail/grid_filter.hpp"
#include "undergrowth/detail/low_quantile.hpp"

using namespace undergrowth::testing;  // NOLINT(google-build-using-namespace): test helpers

TEST_CASE("Portable log and exp match the standard library", "[ground_grid][detail]") {
  std::mt19937_64 rng(1);
  for (int i = 0; i < 20000; ++i) {
    const double x = std::exp(uniform(rng, -700.0, 700.0));
    CHECK(undergrowth::detail::portable_log(x) == Approx(std::log(x)).epsilon(1e-14).margin(1e-15));
    const double y = uniform(rng, -700.0, 700.0);
    CHECK(undergrowth::detail::portable_exp(y) == Approx(std::exp(y)).epsilon(1e-14));
  }
  CHECK(undergrowth::detail::portable_log(1.0) == 0.0);
  CHECK(undergrowth::detail::portable_log(0.0) == -std::numeric_limits<double>::infinity());
  CHECK(std::isnan(undergrowth::detail::portable_log(-1.0)));
  CHECK(undergrowth::detail::portable_log(5e-320) == Approx(std::log(5e-320)).epsilon(1e-12));
  CHECK(undergrowth::detail::portable_exp(0.0) == 1.0);
  CHECK(undergrowth::detail::portable_exp(-800.0) == 0.0);
}

TEST_CASE("The ziggurat draws standard normal variates", "[ground_grid][detail]") {
  const undergrowth::detail::NormalZiggurat zig;
  std::vector<double> x;
  for (std::uint64_t k = 0; k < 200000; ++k) {
    undergrowth::detail::CounterRng rng(
        undergrowth::detail::cell_key(undergrowth::detail::row_key(1, 3, k), 2));
    x.push_back(zig(rng));
  }
  double m = 0.0;
  double v = 0.0;
  double tail = 0.0;
  for (const double xi : x) {
    m += xi;
    v += xi * xi;
    tail += std::abs(xi) > 3.0 ? 1.0 : 0.0;
  }
  m /= static_cast<double>(x.size());
  v = v / static_cast<double>(x.size()) - m * m;
  CHECK(std::abs(m) < 0.01);  // 4.5 standard errors
  CHECK(v == Approx(1.0).margin(0.015));
  CHECK(tail / static_cast<double>(x.size()) == Approx(0.0027).margin(0.0006));
  std::sort(x.begin(), x.end());
  double d = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double f = 0.5 * std::erfc(-x[i] / std::sqrt(2.0));
    d = std::max(d, std::abs(f - (static_cast<double>(i) + 0.5) / static_cast<double>(x.size())));
  }
  CHECK(d < 1.95 / std::sqrt(static_cast<double>(x.size())));  // KS at the 0.1 % level
}

TEST_CASE("The exponential ziggurat draws Exp(1) variates", "[ground_grid][detail]") {
  const undergrowth::detail::ExponentialZiggurat zig;
  std::vector<double> x;
  for (std::uint64_t k = 0; k < 200000; ++k) {
    undergrowth::detail::CounterRng rng(
        undergrowth::detail::cell_key(undergrowth::detail::row_key(5, 7, k), -4));
    x.push_back(zig(rng));
  }
  double m = 0.0;
  double tail = 0.0;
  for (const double xi : x) {
    m += xi;
    tail += xi > 7.69711747013104972 ? 1.0 : 0.0;  // beyond the ziggurat's base layer
  }
  m /= static_cast<double>(x.size());
  CHECK(m == Approx(1.0).margin(0.01));  // 4.5 standard errors
  CHECK(tail / static_cast<double>(x.size()) ==
        Approx(std::exp(-7.69711747013104972)).margin(2e-4));
  std::sort(x.begin(), x.end());
  double d = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double f = 1.0 - std::exp(-x[i]);
    d = std::max(d, std::abs(f - (static_cast<double>(i) + 0.5) / static_cast<double>(x.size())));
  }
  CHECK(d < 1.95 / std::sqrt(static_cast<double>(x.size())));  // KS at the 0.1 % level
}

namespace {
/// 2-D box filter of radius R (rows pass, then columns). `out` is resized; `tmp` is scratch.
template <typename T, typename Op>
void box_filter(const std::vector<T>& in,
                std::size_t cols,
                std::size_t rows,
                std::size_t radius,
                T identity,
                Op op,
                std::vector<T>& out,
                std::vector<T>& tmp,
                std::vector<T>& g,
                std::vector<T>& h) {
  out.resize(in.size());
  tmp.resize(in.size());
  for (std::size_t r = 0; r < rows; ++r) {
    undergrowth::detail::line_filter(in.data() + r * cols, 1, tmp.data() + r * cols, 1, cols,
                                     radius, identity, op, g, h);
  }
  for (std::size_t c = 0; c < cols; ++c) {
    undergrowth::detail::line_filter(tmp.data() + c, cols, out.data() + c, cols, rows, radius,
                                     identity, op, g, h);
  }
}

}  // namespace

TEST_CASE("Box min/max filters equal brute force", "[ground_grid][detail]") {
  std::mt19937_64 rng(4);
  for (const std::size_t radius : {0U, 1U, 2U, 3U, 5U, 9U}) {
    const std::size_t cols = 13;
    const std::size_t rows = 7;
    std::vector<int> in(cols * rows);
    for (int& v : in) v = static_cast<int>(uniform(rng, -100.0, 100.0));
    std::vector<int> out, tmp, g, h;
    box_filter(
        in, cols, rows, radius, std::numeric_limits<int>::max(),
        [](int a, int b) { return std::min(a, b); }, out, tmp, g, h);
    for (std::size_t r = 0; r < rows; ++r) {
      for (std::size_t c = 0; c < cols; ++c) {
        int want = std::numeric_limits<int>::max();
        for (std::size_t rr = 0; rr < rows; ++rr) {
          for (std::size_t cc = 0; cc < cols; ++cc) {
            const auto dr =
                static_cast<std::size_t>(std::abs(static_cast<long>(rr) - static_cast<long>(r)));
            const auto dc =
                static_cast<std::size_t>(std::abs(static_cast<long>(cc) - static_cast<long>(c)));
            if (dr <= radius && dc <= radius) want = std::min(want, in[rr * cols + cc]);
          }
        }
        CHECK(out[r * cols + c] == want);
      }
    }
  }
}

TEST_CASE("The whole-row box filter equals brute force over any rectangle",
          "[ground_grid][detail]") {
  // detail::box_filter() (the fast path of the bounds) against the truncated window of its
  // contract, over random rectangles and radii, min and max; cells outside the rectangle stay.
  std::mt19937_64 rng(6);
  constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
  for (int trial = 0; trial < 300; ++trial) {
    const auto cols = static_cast<std::size_t>(uniform(rng, 1.0, 40.0));
    const auto rows = static_cast<std::size_t>(uniform(rng, 1.0, 30.0));
    const auto radius = static_cast<std::size_t>(
        uniform(rng, 0.0, static_cast<double>(undergrowth::detail::kMaxBoxRadius) + 0.999));
    const auto c0 = static_cast<std::size_t>(uniform(rng, 0.0, static_cast<double>(cols)));
    const auto c1 = static_cast<std::size_t>(
        uniform(rng, static_cast<double>(c0) + 1.0, static_cast<double>(cols) + 0.999));
    const auto r0 = static_cast<std::size_t>(uniform(rng, 0.0, static_cast<double>(rows)));
    const auto r1 = static_cast<std::size_t>(
        uniform(rng, static_cast<double>(r0) + 1.0, static_cast<double>(rows) + 0.999));
    std::vector<std::int32_t> in(cols * rows);
    for (std::int32_t& v : in) {
      v = uniform(rng, 0.0, 1.0) < 0.3 ? kMax : static_cast<std::int32_t>(uniform(rng, -50, 50));
    }
    const bool use_min = trial % 2 == 0;
    const auto op = [use_min](std::int32_t a, std::int32_t b) {
      return use_min ? (a < b ? a : b) : (a > b ? a : b);
    };
    std::vector<std::int32_t> out(cols * rows, -12345);
    std::vector<std::int32_t> buf;
    undergrowth::detail::box_filter(in.data(), out.data(), cols, rows, c0, c1, r0, r1, radius, op,
                                    buf);
    for (std::size_t r = 0; r < rows; ++r) {
      for (std::size_t c = 0; c < cols; ++c) {
        std::int32_t want = -12345;  // untouched outside the rectangle
        if (r >= r0 && r < r1 && c >= c0 && c < c1) {
          want = use_min ? kMax : std::numeric_limits<std::int32_t>::min();
          for (std::size_t rr = r > radius ? r - radius : 0; rr < std::min(rows, r + radius + 1);
               ++rr) {
            for (std::size_t cc = c > radius ? c - radius : 0; cc < std::min(cols, c + radius + 1);
                 ++cc) {
              want = op(want, in[rr * cols + cc]);
            }
          }
        }
        REQUIRE(out[r * cols + c] == want);
      }
    }
  }
}

TEST_CASE("Ranks of nine values from sorted column triples equal std::sort's",
          "[ground_grid][detail]") {
  // sort_column_triples() then rank_of_sorted_triples() (the 3 x 3 neighbourhood lows of the
  // bounds), in 32 and 16 bits, against sorting the nine: INT32_MAX (no data) sorts last, ties
  // occur, the rank depends on how many of the nine have data.
  std::mt19937_64 rng(5);
  constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
  constexpr std::size_t kN = 300;  // more than one of the functions' blocks of 256
  for (int trial = 0; trial < 60; ++trial) {
    const bool narrow = trial % 2 == 1;
    const std::int32_t base = narrow ? static_cast<std::int32_t>(uniform(rng, -1e6, 1e6)) : 0;
    const double spread = narrow ? 32766.0 : (trial % 4 == 0 ? 6.0 : 2e9);
    std::vector<std::int32_t> col[3][3];  // [column offset][row]: the nine values per column i
    for (auto& c : col) {
      for (auto& v : c) {
        v.resize(kN);
        for (std::int32_t& x : v) {
          const double u = uniform(rng, 0.0, 1.0);
          const double off = uniform(rng, 0.0, spread);
          x = u < 0.25 ? kMax
                       : static_cast<std::int32_t>(
                             std::min(static_cast<double>(base) + std::floor(off), 2147483646.0));
        }
      }
    }
    const auto rank = [](auto m) {
      return m / 2;
    };  // the canopy rule's median
    std::vector<std::int32_t> got(kN);
    const auto run = [&](auto tag) {
      using T = decltype(tag);
      std::vector<T> t[3][4];
      for (std::size_t k = 0; k < 3; ++k) {
        for (auto& v : t[k]) v.resize(kN);
        undergrowth::detail::sort_column_triples<T>(
            col[k][0].data(), col[k][1].data(), col[k][2].data(), kN, base,
            {t[k][0].data(), t[k][1].data(), t[k][2].data(), t[k][3].data()});
      }
      const auto view = [&](std::size_t k) {
        return std::array<const T*, 4>{t[k][0].data(), t[k][1].data(), t[k][2].data(),
                                       t[k][3].data()};
      };
      undergrowth::detail::rank_of_sorted_triples<T>(view(0), view(1), view(2), kN, rank, base,
                                                     got.data());
    };
    if (narrow) {
      run(std::int16_t{});
    } else {
      run(std::int32_t{});
    }
    for (std::size_t i = 0; i < kN; ++i) {
      std::vector<std::int32_t> nine;
      for (const auto& c : col) {
        for (const auto& v : c) nine.push_back(v[i]);
      }
      std::sort(nine.begin(), nine.end());
      const auto m = static_cast<std::size_t>(
          std::count_if(nine.begin(), nine.end(), [](std::int32_t x) { return x != kMax; }));
      REQUIRE(got[i] == nine[m / 2]);
    }
  }
}

TEST_CASE("The thread pool runs every participant once per job", "[ground_grid][detail]") {
  undergrowth::detail::ThreadPool pool(3);
  for (int job = 0; job < 200; ++job) {
    std::vector<int> hits(3, 0);
    pool.run([&](int t) { hits[static_cast<std::size_t>(t)] += 1; });
    CHECK(hits == std::vector<int>{1, 1, 1});
  }
  CHECK_THROWS_AS(pool.run([](int t) {
    if (t == 1) throw std::runtime_error("worker");
  }),
                  std::runtime_error);
  std::size_t covered = 0;
  for (int t = 0; t < 3; ++t) {
    const undergrowth::detail::Range r = undergrowth::detail::split_range(10, 3, t);
    covered += r.end - r.begin;
  }
  CHECK(covered == 10);
}

TEST_CASE("Workers cover a range exactly once, in contiguous shares", "[ground_grid][detail]") {
  for (const int threads : {1, 2, 3}) {
    undergrowth::detail::Workers workers(threads);
    REQUIRE(workers.size() == threads);
    for (const std::size_t n :
         {std::size_t{0}, std::size_t{1}, std::size_t{7}, std::size_t{1000}}) {
      std::vector<int> hits(n, 0);
      std::vector<int> owner(n, -1);
      workers.for_ranges(n, [&](std::size_t b, std::size_t e, int t) {
        for (std::size_t i = b; i < e; ++i) {
          ++hits[i];
          owner[i] = t;
        }
      });
      for (std::size_t i = 0; i < n; ++i) {
        REQUIRE(hits[i] == 1);
        if (i > 0) REQUIRE(owner[i] >= owner[i - 1]);  // contiguous, in participant order
      }
      std::vector<int> each(n, 0);
      workers.for_each(n, [&](std::size_t i) { ++each[i]; });
      CHECK(std::count(each.begin(), each.end(), 1) == static_cast<long>(n));
    }
  }
}
