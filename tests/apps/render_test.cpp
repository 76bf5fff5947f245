// SPDX-License-Identifier: BSD-3-Clause
// Tests for apps/render: colour maps and scales, rasterisation (orientation, unknown cells), plots,
// figure composition. The hidden [.samples] case writes sample figures for looking at.

#include "render/render.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace ur = undergrowth::render;
using undergrowth::Grid;
using undergrowth::GridGeometry;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

GridGeometry geometry(int rows, int cols, double res = 0.1, double x0 = 0.0, double y0 = 0.0) {
  GridGeometry g;
  g.rows = rows;
  g.cols = cols;
  g.resolution = res;
  g.origin = undergrowth::Position2(x0, y0);
  return g;
}

bool is_nan_color(const cv::Vec3b& c) {
  return c == ur::kNanLight || c == ur::kNanDark;
}

// The colour of grid cell (row, col) in a raster drawn at `ppc` pixels per cell (row 0 at the
// bottom): the centre pixel of its block.
cv::Vec3b cell_pixel(const cv::Mat& raster, int rows, int row, int col, int ppc) {
  return raster.at<cv::Vec3b>((rows - 1 - row) * ppc + ppc / 2, col * ppc + ppc / 2);
}

std::size_t count_color(const cv::Mat& image, const cv::Vec3b& color) {
  std::size_t n = 0;
  for (int r = 0; r < image.rows; ++r) {
    for (int c = 0; c < image.cols; ++c) n += image.at<cv::Vec3b>(r, c) == color ? 1 : 0;
  }
  return n;
}

cv::Vec3b to_vec(const cv::Scalar& s) {
  return {static_cast<unsigned char>(s[0]), static_cast<unsigned char>(s[1]),
          static_cast<unsigned char>(s[2])};
}

}  // namespace

TEST_CASE("colour maps: ends match OpenCV's tables and never hit the unknown colours", "[render]") {
  for (const auto& [map, cv_map] : {std::pair{ur::ColorMap::kViridis, cv::COLORMAP_VIRIDIS},
                                    std::pair{ur::ColorMap::kTurbo, cv::COLORMAP_TURBO}}) {
    cv::Mat ramp(1, 256, CV_8UC1);
    for (int i = 0; i < 256; ++i) ramp.at<unsigned char>(0, i) = static_cast<unsigned char>(i);
    cv::Mat expected;
    cv::applyColorMap(ramp, expected, cv_map);
    CHECK(ur::colormap_color(map, 0.0) == expected.at<cv::Vec3b>(0, 0));
    CHECK(ur::colormap_color(map, 1.0) == expected.at<cv::Vec3b>(0, 255));
    CHECK(ur::colormap_color(map, 100.0 / 255.0) == expected.at<cv::Vec3b>(0, 100));
    CHECK(ur::colormap_color(map, -3.0) == expected.at<cv::Vec3b>(0, 0));  // clamped
    CHECK(ur::colormap_color(map, 7.0) == expected.at<cv::Vec3b>(0, 255));
  }
  for (const ur::ColorMap map :
       {ur::ColorMap::kViridis, ur::ColorMap::kTurbo, ur::ColorMap::kDiverging}) {
    for (int i = 0; i < 256; ++i) CHECK_FALSE(is_nan_color(ur::colormap_color(map, i / 255.0)));
    CHECK(ur::colormap_color(map, std::nan("")) == ur::kNanLight);
  }
  // Diverging: blue (B > R) at the low end, red at the high end, near-white in the middle.
  const cv::Vec3b lo = ur::colormap_color(ur::ColorMap::kDiverging, 0.0);
  const cv::Vec3b mid = ur::colormap_color(ur::ColorMap::kDiverging, 0.5);
  const cv::Vec3b hi = ur::colormap_color(ur::ColorMap::kDiverging, 1.0);
  CHECK(lo[0] > lo[2]);
  CHECK(hi[2] > hi[0]);
  CHECK(std::min({mid[0], mid[1], mid[2]}) >= 240);
}

TEST_CASE("ColorScale::validate and color_of", "[render]") {
  ur::ColorScale s;
  s.min = -1.0;
  s.max = 3.0;
  CHECK_NOTHROW(s.validate());
  CHECK(ur::color_of(s, -1.0) == ur::colormap_color(s.map, 0.0));
  CHECK(ur::color_of(s, 3.0) == ur::colormap_color(s.map, 1.0));
  CHECK(ur::color_of(s, 1.0) == ur::colormap_color(s.map, 0.5));
  CHECK(ur::color_of(s, std::numeric_limits<double>::infinity()) == ur::kNanLight);
  s.max = -1.0;
  CHECK_THROWS_AS(s.validate(), std::invalid_argument);
  s.max = std::nan("");
  CHECK_THROWS_AS(s.validate(), std::invalid_argument);
  s.max = 3.0;
  s.display_factor = 0.0;
  CHECK_THROWS_AS(s.validate(), std::invalid_argument);
}

TEST_CASE("rasterize: size, type, cell colours, min and max colours", "[render]") {
  const int rows = 3;
  const int cols = 4;
  const int ppc = 5;
  Grid<float> grid(geometry(rows, cols));
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) grid(r, c) = static_cast<float>(r * cols + c);
  }
  ur::ColorScale scale;
  scale.min = 0.0;
  scale.max = rows * cols - 1.0;
  scale.map = ur::ColorMap::kTurbo;
  const cv::Mat raster = ur::rasterize(grid, scale, ppc);
  REQUIRE(raster.type() == CV_8UC3);
  REQUIRE(raster.rows == rows * ppc);
  REQUIRE(raster.cols == cols * ppc);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      // Every pixel of the cell's block has the cell's colour.
      const cv::Vec3b expected = ur::color_of(scale, grid(r, c));
      for (int dy = 0; dy < ppc; ++dy) {
        for (int dx = 0; dx < ppc; ++dx) {
          REQUIRE(raster.at<cv::Vec3b>((rows - 1 - r) * ppc + dy, c * ppc + dx) == expected);
        }
      }
    }
  }
  CHECK(cell_pixel(raster, rows, 0, 0, ppc) == ur::colormap_color(scale.map, 0.0));
  CHECK(cell_pixel(raster, rows, rows - 1, cols - 1, ppc) == ur::colormap_color(scale.map, 1.0));

  CHECK(ur::fit_pixels_per_cell(geometry(100, 50), 800) == 8);
  CHECK(ur::fit_pixels_per_cell(geometry(2000, 50), 800) == 1);
  CHECK(ur::fit_pixels_per_cell(geometry(2, 2), 800) == 64);
  CHECK_THROWS_AS(ur::fit_pixels_per_cell(geometry(2, 2), 0), std::invalid_argument);

  CHECK_THROWS_AS(ur::rasterize(grid, scale, 0), std::invalid_argument);
  CHECK_THROWS_AS(ur::rasterize(grid, scale, 65), std::invalid_argument);
  CHECK_THROWS_AS(ur::rasterize(Grid<float>(geometry(0, 0)), scale, 2), std::invalid_argument);
}

TEST_CASE("rasterize: y is flipped (row 0 at the bottom) and +x is to the right", "[render]") {
  const int rows = 10;
  const int cols = 8;
  const int ppc = 3;
  Grid<float> grid(geometry(rows, cols), 0.0f);
  for (int c = 0; c < cols; ++c) grid(0, c) = 1.0f;  // row 0 = lowest y
  ur::ColorScale scale;                              // [0, 1]
  const cv::Mat raster = ur::rasterize(grid, scale, ppc);
  const cv::Vec3b high = ur::colormap_color(scale.map, 1.0);
  const cv::Vec3b low = ur::colormap_color(scale.map, 0.0);
  CHECK(raster.at<cv::Vec3b>(raster.rows - 1, 0) == high);  // bottom row of pixels
  CHECK(raster.at<cv::Vec3b>(0, 0) == low);                 // top row of pixels

  Grid<float> east(geometry(rows, cols), 0.0f);
  for (int r = 0; r < rows; ++r) east(r, cols - 1) = 1.0f;  // highest x
  const cv::Mat raster_east = ur::rasterize(east, scale, ppc);
  CHECK(raster_east.at<cv::Vec3b>(0, raster_east.cols - 1) == high);
  CHECK(raster_east.at<cv::Vec3b>(0, 0) == low);
}

TEST_CASE("rasterize: unknown cells are drawn in the checkered NaN colours", "[render]") {
  const int ppc = 2 * ur::kNanCheckerPx;
  Grid<float> grid(geometry(2, 2), 0.5f);
  grid(1, 0) = kNaN;
  grid(0, 1) = std::numeric_limits<float>::infinity();
  const cv::Mat raster = ur::rasterize(grid, ur::ColorScale{}, ppc);
  for (const auto& [row, col] : {std::pair{1, 0}, std::pair{0, 1}}) {
    std::size_t light = 0;
    std::size_t dark = 0;
    for (int dy = 0; dy < ppc; ++dy) {
      for (int dx = 0; dx < ppc; ++dx) {
        const cv::Vec3b c = raster.at<cv::Vec3b>((1 - row) * ppc + dy, col * ppc + dx);
        REQUIRE(is_nan_color(c));
        light += c == ur::kNanLight ? 1 : 0;
        dark += c == ur::kNanDark ? 1 : 0;
      }
    }
    CHECK(light > 0);  // a checkerboard, not a solid fill
    CHECK(dark > 0);
  }
  // Known cells never look unknown.
  CHECK_FALSE(is_nan_color(cell_pixel(raster, 2, 0, 0, ppc)));
  CHECK_FALSE(is_nan_color(cell_pixel(raster, 2, 1, 1, ppc)));
}

TEST_CASE("percentile, robust_scale and symmetric_scale on known arrays", "[render]") {
  CHECK(ur::percentile({1.0, 2.0, 3.0, 4.0}, 50.0) == Approx(2.5));
  CHECK(ur::percentile({4.0, 1.0, 3.0, 2.0}, 0.0) == 1.0);
  CHECK(ur::percentile({4.0, 1.0, 3.0, 2.0}, 100.0) == 4.0);
  CHECK(ur::percentile({10.0, std::nan(""), 20.0}, 50.0) == Approx(15.0));
  CHECK(std::isnan(ur::percentile({}, 50.0)));
  CHECK_THROWS_AS(ur::percentile({1.0}, 101.0), std::invalid_argument);

  // 0, 1, ..., 100 plus NaN cells, split over two grids: p5 = 5, p90 = 90.
  Grid<float> a(geometry(1, 60), kNaN);
  Grid<float> b(geometry(1, 60), kNaN);
  for (int i = 0; i <= 100; ++i) {
    if (i < 50) {
      a(0, i) = static_cast<float>(i);
    } else {
      b(0, i - 50) = static_cast<float>(i);
    }
  }
  const ur::ColorScale s = ur::robust_scale({&a, &b, nullptr}, 5.0, 90.0, "h [m]");
  CHECK(s.min == Approx(5.0));
  CHECK(s.max == Approx(90.0));
  CHECK(s.label == "h [m]");
  CHECK_THROWS_AS(ur::robust_scale({&a}, 50.0, 50.0), std::invalid_argument);
  CHECK_THROWS_AS(ur::robust_scale({&a}, -1.0, 50.0), std::invalid_argument);

  // Degenerate inputs still give a valid scale.
  const Grid<float> unknown(geometry(3, 3), kNaN);
  const ur::ColorScale empty = ur::robust_scale({&unknown}, 1.0, 99.0);
  CHECK(empty.min == 0.0);
  CHECK(empty.max == 1.0);
  const Grid<float> flat(geometry(3, 3), 2.0f);
  const ur::ColorScale constant = ur::robust_scale({&flat}, 1.0, 99.0);
  CHECK(constant.min < 2.0);
  CHECK(constant.max > 2.0);

  Grid<float> err(geometry(1, 5), kNaN);
  err(0, 0) = -4.0f;
  err(0, 1) = 1.0f;
  err(0, 2) = 2.0f;
  err(0, 3) = -3.0f;  // |err| = 4 1 2 3 -> p100 = 4, p50 = 2.5
  const ur::ColorScale sym = ur::symmetric_scale({&err}, 100.0, "e", 1000.0);
  CHECK(sym.min == -4.0);
  CHECK(sym.max == 4.0);
  CHECK(sym.map == ur::ColorMap::kDiverging);
  CHECK(ur::symmetric_scale({&err}, 50.0).max == Approx(2.5));
  CHECK(ur::symmetric_scale({&unknown}, 98.0).max > 0.0);
}

TEST_CASE("subtract, rmse and fit_quadratic_surface", "[render]") {
  const GridGeometry g = geometry(12, 15, 0.2, -1.0, 3.0);
  Grid<float> quad(g);
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c) {
      const undergrowth::Position2 p = g.cell_center({c, r});
      quad(r, c) = static_cast<float>(0.3 - 0.1 * p.x() + 0.05 * p.y() + 0.02 * p.x() * p.x() -
                                      0.03 * p.x() * p.y() + 0.01 * p.y() * p.y());
    }
  }
  Grid<float> holes = quad;
  holes(3, 4) = kNaN;
  holes(7, 1) = kNaN;
  const Grid<float> fit = ur::fit_quadratic_surface(holes);
  for (std::size_t i = 0; i < fit.data.size(); ++i)
    CHECK(fit.data[i] == Approx(quad.data[i]).margin(1e-4));

  const Grid<float> diff = ur::subtract(holes, fit);
  CHECK(std::isnan(diff(3, 4)));
  CHECK(ur::rmse(diff) < 1e-4);

  Grid<float> e(geometry(1, 3), kNaN);
  e(0, 0) = 3.0f;
  e(0, 1) = -4.0f;  // rms of {3, -4} = sqrt(12.5)
  CHECK(ur::rmse(e) == Approx(std::sqrt(12.5)));
  CHECK(std::isnan(ur::rmse(Grid<float>(geometry(2, 2), kNaN))));

  CHECK_THROWS_AS(ur::subtract(quad, Grid<float>(geometry(12, 14, 0.2, -1.0, 3.0))),
                  std::invalid_argument);
  CHECK_THROWS_AS(ur::subtract(quad, Grid<float>(geometry(12, 15, 0.2, -1.5, 3.0))),
                  std::invalid_argument);
  Grid<float> few(geometry(2, 2), 1.0f);
  CHECK_THROWS_AS(ur::fit_quadratic_surface(few), std::invalid_argument);
}

TEST_CASE("draw_height_map and draw_colorbar: sizes, white background, bar ends", "[render]") {
  Grid<float> grid(geometry(20, 30, 0.1, 2.0, -1.0), 0.0f);
  grid(5, 5) = kNaN;
  ur::ColorScale scale;
  scale.min = -0.1;
  scale.max = 0.2;
  scale.label = "height [mm]";
  scale.display_factor = 1000.0;
  ur::MapStyle style;
  style.title = "ground";
  style.pixels_per_cell = 4;
  const cv::Mat image = ur::draw_height_map(grid, scale, style);
  REQUIRE(image.type() == CV_8UC3);
  CHECK(image.cols > 30 * 4);
  CHECK(image.rows > 20 * 4);
  CHECK(image.at<cv::Vec3b>(0, 0) == cv::Vec3b(255, 255, 255));
  CHECK(count_color(image, ur::color_of(scale, 0.0)) >= 20u * 30u * 16u - 16u);
  CHECK(count_color(image, ur::kNanLight) + count_color(image, ur::kNanDark) >= 16u);

  // A title far wider than the map widens the image rather than being cut off.
  ur::MapStyle long_title = style;
  long_title.title = std::string(200, 'W');
  long_title.colorbar = false;
  CHECK(ur::draw_height_map(grid, scale, long_title).cols > 200 * 8);

  style.axes = false;
  style.colorbar = false;
  style.title.clear();
  const cv::Mat bare = ur::draw_height_map(grid, scale, style);
  CHECK(bare.cols < image.cols);

  const cv::Mat bar = ur::draw_colorbar(scale, 300);
  REQUIRE(bar.type() == CV_8UC3);
  CHECK(bar.rows == 300);
  // The bar's top holds the max colour, its bottom the min colour (somewhere in those rows).
  const auto row_has = [&](int r, const cv::Vec3b& c) {
    for (int x = 0; x < bar.cols; ++x) {
      if (bar.at<cv::Vec3b>(r, x) == c) return true;
    }
    return false;
  };
  bool top_max = false;
  bool bottom_min = false;
  for (int r = 0; r < bar.rows; ++r) {
    if (!top_max && row_has(r, ur::colormap_color(scale.map, 1.0))) top_max = r < 30;
    if (row_has(r, ur::colormap_color(scale.map, 0.0))) bottom_min = r > 200;
  }
  CHECK(top_max);
  CHECK(bottom_min);
  CHECK_THROWS_AS(ur::draw_colorbar(scale, 40), std::invalid_argument);
}

TEST_CASE("max_filter matches a brute-force oracle", "[render]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> step(0.0, 0.3);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<double> x;
  std::vector<double> y;
  double pos = 0.0;
  for (int i = 0; i < 400; ++i) {
    pos += (i % 17 == 0) ? 0.0 : step(rng);  // repeated x values too
    x.push_back(i % 53 == 5 ? std::nan("") : pos);
    y.push_back(i % 11 == 3 ? std::nan("") : noise(rng));
  }
  for (const double window : {0.5, 1.7, 10.0}) {
    const std::vector<double> got = ur::max_filter(x, y, window);
    REQUIRE(got.size() == y.size());
    for (std::size_t i = 0; i < x.size(); ++i) {
      double best = -std::numeric_limits<double>::infinity();
      bool any = false;
      if (std::isfinite(x[i])) {
        for (std::size_t j = 0; j < x.size(); ++j) {
          if (std::isfinite(x[j]) && std::isfinite(y[j]) && std::fabs(x[j] - x[i]) <= window / 2) {
            best = std::max(best, y[j]);
            any = true;
          }
        }
      }
      if (any) {
        REQUIRE(got[i] == best);
      } else {
        REQUIRE(std::isnan(got[i]));
      }
    }
  }
  const std::vector<double> same = ur::max_filter({0.0, 1.0}, {3.0, 4.0}, 0.0);
  CHECK(same == std::vector<double>{3.0, 4.0});
  CHECK_THROWS_AS(ur::max_filter({0.0, 2.0, 1.0}, {1.0, 1.0, 1.0}, 1.0), std::invalid_argument);
  CHECK_THROWS_AS(ur::max_filter({0.0}, {1.0, 2.0}, 1.0), std::invalid_argument);
  CHECK_THROWS_AS(ur::max_filter({0.0}, {1.0}, -1.0), std::invalid_argument);
}

TEST_CASE("draw_line_plot: size, series colours, empty and all-NaN data, bad input", "[render]") {
  ur::PlotOptions options;
  options.title = "t";
  options.xlabel = "distance [m]";
  options.ylabel = "a [m/s^2]";
  options.size = cv::Size(800, 400);
  ur::Series run{"run", {0.0, 1.0, 2.0, 3.0}, {0.0, 1.0, 0.5, 2.0}, cv::Scalar(200, 30, 10), 3};
  const cv::Mat plot = ur::draw_line_plot({run}, {{1.0, 2.0, "ditch"}}, options);
  REQUIRE(plot.type() == CV_8UC3);
  CHECK(plot.size() == options.size);
  CHECK(count_color(plot, to_vec(*run.color)) > 100u);  // the line (and its legend swatch)

  // Crowded interval labels are staggered, reversed and out-of-range intervals handled.
  const std::vector<ur::Interval> crowded{{1.0, 1.1, "first hazard"}, {1.1, 1.2, "second"},
                                          {1.2, 1.3, "third"},        {1.3, 1.4, "fourth"},
                                          {2.5, 2.0, "reversed"},     {10.0, 12.0, "outside"}};
  CHECK(ur::draw_line_plot({run}, crowded, options).size() == options.size);

  // Nothing to draw: handled, not thrown, at the requested size.
  CHECK(ur::draw_line_plot({}, {}, options).size() == options.size);
  const ur::Series empty{"empty", {}, {}, std::nullopt, 2};
  const ur::Series all_nan{"nan", {0.0, 1.0}, {std::nan(""), std::nan("")}, std::nullopt, 2};
  CHECK(ur::draw_line_plot({empty, all_nan}, {{std::nan(""), 1.0, "bad"}}, options).size() ==
        options.size);
  options.max_filter_window = 1.0;
  CHECK(ur::draw_line_plot({run, empty, all_nan}, {}, options).size() == options.size);
  // Automatic colours come from the palette.
  const ur::Series auto_color{"auto", {0.0, 5.0}, {1.0, 1.0}, std::nullopt, 2};
  CHECK(count_color(ur::draw_line_plot({auto_color}, {}, options), to_vec(ur::palette_color(0))) >
        50u);

  const ur::Series bad{"bad", {0.0, 1.0}, {1.0}, std::nullopt, 2};
  CHECK_THROWS_AS(ur::draw_line_plot({bad}, {}, options), std::invalid_argument);
  const ur::Series thick{"thick", {0.0}, {1.0}, std::nullopt, 0};
  CHECK_THROWS_AS(ur::draw_line_plot({thick}, {}, options), std::invalid_argument);
  options.max_filter_window = -1.0;
  CHECK_THROWS_AS(ur::draw_line_plot({run}, {}, options), std::invalid_argument);
  options.max_filter_window = 0.0;
  options.y_min = 1.0;
  options.y_max = 1.0;
  CHECK_THROWS_AS(ur::draw_line_plot({run}, {}, options), std::invalid_argument);
  options.y_min.reset();
  options.y_max.reset();
  options.size = cv::Size(100, 100);
  CHECK_THROWS_AS(ur::draw_line_plot({run}, {}, options), std::invalid_argument);
}

TEST_CASE("draw_route_on_map draws routes and markers in their colours", "[render]") {
  Grid<float> grid(geometry(40, 60), 0.0f);
  ur::ColorScale scale;
  scale.min = -1.0;
  scale.max = 1.0;
  const cv::Scalar red(0, 0, 255);
  ur::Route route{"run 1", {{0.5, 0.5}, {5.5, 3.5}, {std::nan(""), 0.0}, {1.0, 3.0}}, red};
  ur::MapStyle style;
  style.pixels_per_cell = 4;
  const cv::Mat plain = ur::draw_height_map(grid, scale, style);
  const cv::Mat routed =
      ur::draw_route_on_map(grid, scale, {route}, {{{3.0, 2.0}, "ditch", 0.5}}, style);
  CHECK(routed.size() == plain.size());
  CHECK(count_color(plain, to_vec(red)) == 0u);
  CHECK(count_color(routed, to_vec(red)) > 200u);
}

TEST_CASE("compose_figure5: layout, width limit, and mismatched panels throw", "[render]") {
  const GridGeometry g = geometry(50, 60);
  Grid<float> truth(g);
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c) truth(r, c) = static_cast<float>(0.01 * r + 0.002 * c);
  }
  Grid<float> high = truth;
  for (float& v : high.data) v += 0.05f;
  Grid<float> low = truth;
  for (float& v : low.data) v -= 0.03f;
  low(3, 3) = kNaN;
  const std::vector<ur::Panel> maps{{"Mean", high}, {"Minimum", low}};
  ur::Figure5Options options;
  options.max_width = 1200;
  const cv::Mat fig = ur::compose_figure5(truth, maps, {}, options);
  REQUIRE(fig.type() == CV_8UC3);
  CHECK(fig.cols <= options.max_width);
  CHECK(fig.cols >= options.max_width / 2);
  options.detrend = true;
  CHECK(ur::compose_figure5(truth, maps, {}, options).cols <= options.max_width);
  CHECK_FALSE(ur::compose_figure5(truth, {}, {}, options).empty());

  const std::vector<ur::Panel> errors{{"Mean error", ur::subtract(high, truth)},
                                      {"Minimum error", ur::subtract(low, truth)}};
  CHECK_NOTHROW(ur::compose_figure5(truth, maps, errors, options));

  const Grid<float> small(geometry(50, 59), 0.0f);
  CHECK_THROWS_AS(ur::compose_figure5(truth, {{"Mean", small}}, {}, options),
                  std::invalid_argument);
  CHECK_THROWS_AS(ur::compose_figure5(truth, maps, {{"Mean error", small}, errors[1]}, options),
                  std::invalid_argument);
  CHECK_THROWS_AS(ur::compose_figure5(truth, maps, {errors[0]}, options), std::invalid_argument);
  // A grid wider than max_width at one pixel per cell is scaled down to fit.
  const Grid<float> wide(geometry(30, 900), 0.5f);
  const cv::Mat wide_fig = ur::compose_figure5(wide, {{"a", wide}, {"b", wide}}, {}, options);
  CHECK(wide_fig.cols <= options.max_width);
  CHECK(wide_fig.cols >= options.max_width / 2);

  const Grid<float> shifted(geometry(50, 60, 0.1, 1.0, 0.0), 0.0f);
  CHECK_THROWS_AS(ur::compose_figure5(truth, {{"Mean", shifted}}, {}, options),
                  std::invalid_argument);
}

TEST_CASE("stack helpers and compose_figure6", "[render]") {
  const cv::Mat a(10, 20, CV_8UC3, cv::Scalar(0, 0, 0));
  const cv::Mat b(30, 5, CV_8UC3, cv::Scalar(0, 0, 0));
  const cv::Mat v = ur::stack_vertical({a, cv::Mat(), b}, 4);
  CHECK(v.size() == cv::Size(20, 44));
  const cv::Mat h = ur::stack_horizontal({a, b}, 0, ur::Align::kEnd);
  CHECK(h.size() == cv::Size(25, 30));
  CHECK(h.at<cv::Vec3b>(0, 0) == cv::Vec3b(255, 255, 255));  // a sits at the bottom
  CHECK(h.at<cv::Vec3b>(29, 0) == cv::Vec3b(0, 0, 0));
  CHECK_THROWS_AS(ur::stack_vertical({cv::Mat(3, 3, CV_8UC1)}), std::invalid_argument);
  CHECK(ur::add_title(a, "title").rows > a.rows);

  Grid<float> map(geometry(30, 120), 0.0f);
  ur::Figure6Options options;
  options.plot.size = cv::Size(900, 300);
  const cv::Mat fig = ur::compose_figure6(
      {{"run", {0.0, 10.0}, {1.0, 2.0}, std::nullopt, 2}}, {{2.0, 3.0, "ditch"}}, map,
      {{"run", {{0.5, 0.5}, {11.0, 2.5}}, std::nullopt}}, {}, options);
  REQUIRE(fig.type() == CV_8UC3);
  CHECK(fig.cols >= 900);
  CHECK(fig.rows > 300);
}

// ---- sample figures (hidden; run with `render_test "[.samples]"`) ------------------------------

namespace {

// A paper-like stubble field: a gentle slope and curvature, rows of furrows, a ditch, posts.
Grid<float> sample_truth(const GridGeometry& g) {
  Grid<float> t(g);
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c) {
      const undergrowth::Position2 p = g.cell_center({c, r});
      double z = 0.04 * p.x() - 0.02 * p.y() + 0.004 * (p.x() - 5) * (p.x() - 5) +
                 0.02 * std::sin(p.y() * 2.5) + 0.01 * std::sin(p.x() * 1.3 + p.y());
      const double ditch = p.x() - 0.3 * p.y() - 6.0;
      z -= 0.12 * std::exp(-ditch * ditch / 0.18);
      for (const auto& post :
           {undergrowth::Position2(2.0, 2.0), undergrowth::Position2(8.0, 7.5)}) {
        if ((p - post).norm() < 0.25) z += 0.25;
      }
      t(r, c) = static_cast<float>(z);
    }
  }
  return t;
}

Grid<float> sample_estimate(const Grid<float>& truth, double bias, double sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  Grid<float> e = truth;
  const GridGeometry& g = truth.geometry;
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.cols; ++c) {
      const undergrowth::Position2 p = g.cell_center({c, r});
      // Unobserved: outside a wedge in front of the sensor at (5, -2).
      if (std::fabs(p.x() - 5.0) > 0.55 * (p.y() + 2.0)) {
        e(r, c) = kNaN;
        continue;
      }
      e(r, c) = static_cast<float>(truth(r, c) + bias + noise(rng));
    }
  }
  return e;
}

}  // namespace

TEST_CASE("write sample figures", "[.samples]") {
  const char* env = std::getenv("UNDERGROWTH_RENDER_SAMPLES");
  const std::string dir = env != nullptr ? env : "/tmp";
  const GridGeometry g = geometry(100, 100, 0.1, 0.0, 0.0);
  const Grid<float> truth = sample_truth(g);

  // ground.png analogue.
  const Grid<float> ground = sample_estimate(truth, 0.0, 0.015, 1);
  ur::MapStyle style;
  style.title = "Estimated ground height (proposed), 10 m x 10 m at 0.1 m";
  style.pixels_per_cell = 6;
  const ur::ColorScale scale =
      ur::robust_scale({&ground}, 1.0, 99.0, "height [mm]", ur::ColorMap::kViridis, 1000.0);
  REQUIRE(cv::imwrite(dir + "/render_ground.png", ur::draw_height_map(ground, scale, style)));

  // Figure 5 analogue.
  const std::vector<ur::Panel> maps{{"Mean", sample_estimate(truth, 0.09, 0.04, 2)},
                                    {"Median", sample_estimate(truth, 0.07, 0.03, 3)},
                                    {"Minimum", sample_estimate(truth, -0.08, 0.06, 4)},
                                    {"Proposed", sample_estimate(truth, 0.0, 0.02, 5)}};
  ur::Figure5Options options;
  REQUIRE(cv::imwrite(dir + "/render_figure5.png", ur::compose_figure5(truth, maps, {}, options)));
  options.detrend = true;
  REQUIRE(cv::imwrite(dir + "/render_figure5_detrended.png",
                      ur::compose_figure5(truth, maps, {}, options)));

  // Figure 6 analogue: two runs along a 60 m route, with and without speed control.
  const GridGeometry dg = geometry(120, 640, 0.1, 0.0, -6.0);
  Grid<float> drive_map(dg);
  for (int r = 0; r < dg.rows; ++r) {
    for (int c = 0; c < dg.cols; ++c) {
      const undergrowth::Position2 p = dg.cell_center({c, r});
      const double ditch = p.x() - 22.0;
      const double bump = p.x() - 45.0;
      drive_map(r, c) = static_cast<float>(0.002 * p.x() + 0.03 * std::sin(0.3 * p.x() + p.y()) -
                                           0.25 * std::exp(-ditch * ditch / 0.5) +
                                           0.12 * std::exp(-bump * bump / 0.3));
    }
  }
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.4);
  std::vector<ur::Series> runs{{"without speed control", {}, {}, std::nullopt, 2},
                               {"with speed control", {}, {}, std::nullopt, 2}};
  std::vector<ur::Route> routes{{"without speed control", {}, std::nullopt},
                                {"with speed control", {}, std::nullopt}};
  for (int i = 0; i <= 1200; ++i) {
    const double s = i * 0.05;
    const double ditch = std::exp(-(s - 22.0) * (s - 22.0) / 1.0);
    const double bump = std::exp(-(s - 45.0) * (s - 45.0) / 0.6);
    runs[0].x.push_back(s);
    runs[0].y.push_back(std::fabs(noise(rng) + 6.0 * ditch + 3.5 * bump));
    runs[1].x.push_back(s);
    runs[1].y.push_back(std::fabs(0.8 * noise(rng) + 1.5 * ditch + 2.2 * bump));
    routes[0].points.emplace_back(s + 1.0, 0.8 * std::sin(s / 9.0) + 0.3);
    routes[1].points.emplace_back(s + 1.0, 0.8 * std::sin(s / 9.0) - 0.3);
  }
  ur::Figure6Options f6;
  f6.plot.title = "Vertical acceleration (max-filtered over 1 m)";
  f6.plot.xlabel = "distance along the route [m]";
  f6.plot.ylabel = "vertical acceleration [m/s^2]";
  f6.plot.max_filter_window = 1.0;
  f6.plot.include_zero = true;
  f6.plot.reference_lines = {{2.5, "a_max = 2.5 m/s^2"}};
  const std::vector<ur::Interval> hazards{{20.5, 23.5, "ditch"}, {44.0, 46.0, "bump"}};
  const std::vector<ur::Marker> markers{{{23.0, 0.2}, "ditch", 1.2}, {{46.0, 0.0}, "bump", 1.0}};
  // A plain line plot with crowded intervals and a series without data.
  ur::PlotOptions crowded = f6.plot;
  crowded.size = cv::Size(900, 360);
  crowded.title = "Crowded intervals";
  std::vector<ur::Series> some = runs;
  some.push_back({"empty run", {}, {}, std::nullopt, 2});
  REQUIRE(cv::imwrite(dir + "/render_plot_crowded.png", ur::draw_line_plot(some,
                                                                           {{20.0, 21.0, "ditch A"},
                                                                            {21.0, 22.0, "ditch B"},
                                                                            {22.0, 23.0, "ditch C"},
                                                                            {23.0, 24.0, "D"},
                                                                            {44.0, 46.0, "bump"}},
                                                                           crowded)));
  REQUIRE(cv::imwrite(dir + "/render_figure6.png",
                      ur::compose_figure6(runs, hazards, drive_map, routes, markers, f6)));
}
