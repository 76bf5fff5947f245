// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Figures: height maps, colour bars, line plots, routes over maps, and the paper's Figure 5 and
/// Figure 6 analogues. Every function returns a CV_8UC3 BGR image on a white background (the
/// caller writes it, e.g. with cv::imwrite). Nothing here reads or writes files.
///
/// Map orientation: +x right, +y up. A grid's row 0 holds the lowest y, so it is drawn at the
/// bottom of the image (the raster is flipped vertically). Unknown cells (NaN or +-inf) are drawn
/// as a light grey checkerboard (kNanLight / kNanDark), so they read as "transparent".
///
/// Text (titles, labels, names) is drawn with OpenCV's Hershey font, which has ASCII only: write
/// "m/s^2", "estimate - truth".
///
/// Errors: bad parameters (an empty grid, mismatched sizes, a colour scale with max <= min, ...)
/// throw std::invalid_argument naming the problem.

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "undergrowth/grid/grid.hpp"

namespace undergrowth::render {

// ---- colour maps and scales -----------------------------------------------------------------

enum class ColorMap {
  kViridis,    ///< perceptually uniform, dark blue (low) to yellow (high); OpenCV's table
  kTurbo,      ///< rainbow-like but smooth, blue (low) to red (high); OpenCV's table
  kDiverging,  ///< blue (low) - near-white (centre) - red (high), ColorBrewer RdBu reversed
};

/// The two checkerboard colours of unknown cells (BGR). Neither occurs in any colour map.
inline const cv::Vec3b kNanLight(236, 236, 236);
inline const cv::Vec3b kNanDark(206, 206, 206);
/// Side of one checkerboard square [px].
inline constexpr int kNanCheckerPx = 6;

/// Maps values (grid units, e.g. metres) linearly onto a colour map: `min` gets the first colour,
/// `max` the last; values outside clamp to the end colours.
struct ColorScale {
  double min = 0.0;
  double max = 1.0;
  std::string label;  ///< colour-bar caption with its display unit, e.g. "height [mm]"
  ColorMap map = ColorMap::kViridis;
  double display_factor = 1.0;  ///< tick label = value * display_factor (1000: metres shown as mm)

  /// @throws std::invalid_argument unless min, max finite, max > min, display_factor finite > 0.
  void validate() const;
};

/// Colour (BGR) of the map at t in [0, 1] (clamped; NaN gives kNanLight). 256-entry table: t is
/// rounded to the nearest of 256 levels, so colormap_color(m, 0) is the table's first entry and
/// colormap_color(m, 1) its last.
[[nodiscard]] cv::Vec3b colormap_color(ColorMap map, double t);

/// Colour of `value` under `scale`; non-finite values give kNanLight.
[[nodiscard]] cv::Vec3b color_of(const ColorScale& scale, double value);

/// The pct-th percentile (0..100) of the finite entries of `values`, interpolating linearly between
/// order statistics (numpy's default). NaN when there is no finite entry.
/// @throws std::invalid_argument for pct outside [0, 100].
[[nodiscard]] double percentile(std::vector<double> values, double pct);

/// A scale from the lo_pct and hi_pct percentiles of the finite cells of all `grids` (outliers do
/// not wash the map out). No finite cell at all: [0, 1]. All equal to v: [v - d, v + d] with
/// d = max(1e-3, 1e-3 |v|). Null pointers are skipped.
/// @throws std::invalid_argument unless 0 <= lo_pct < hi_pct <= 100.
[[nodiscard]] ColorScale robust_scale(const std::vector<const Grid<float>*>& grids,
                                      double lo_pct,
                                      double hi_pct,
                                      const std::string& label = "",
                                      ColorMap map = ColorMap::kViridis,
                                      double display_factor = 1.0);

/// A diverging scale [-L, L] centred on 0, L = the pct-th percentile of |value| over the finite
/// cells of all `grids` (for error maps). No finite cell, or L == 0: L = 1e-3.
/// @throws std::invalid_argument unless 0 < pct <= 100.
[[nodiscard]] ColorScale symmetric_scale(const std::vector<const Grid<float>*>& grids,
                                         double pct,
                                         const std::string& label = "",
                                         double display_factor = 1.0);

// ---- grid helpers used by the figures ---------------------------------------------------------

/// a - b cell by cell; NaN where either is not finite.
/// @throws std::invalid_argument when the geometries differ.
[[nodiscard]] Grid<float> subtract(const Grid<float>& a, const Grid<float>& b);

/// Root mean square of the finite cells [grid units]; NaN when there is none.
[[nodiscard]] double rmse(const Grid<float>& error);

/// Least-squares fit of z = c0 + c1 x + c2 y + c3 x^2 + c4 x y + c5 y^2 (x, y: world cell centres
/// [m]) to the finite cells, evaluated at every cell (the paper's "second order surface", Sec. 5.1,
/// used to detrend maps for display).
/// @throws std::invalid_argument with fewer than 6 finite cells.
[[nodiscard]] Grid<float> fit_quadratic_surface(const Grid<float>& grid);

// ---- single maps --------------------------------------------------------------------------

/// The map alone: cols * pixels_per_cell wide, rows * pixels_per_cell high, nearest-neighbour
/// (each cell a solid square), flipped so that row 0 is at the bottom.
/// @throws std::invalid_argument for an empty grid or pixels_per_cell outside [1, 64].
[[nodiscard]] cv::Mat rasterize(const Grid<float>& grid,
                                const ColorScale& scale,
                                int pixels_per_cell);

/// The largest pixels_per_cell in [1, 64] for which the grid's longer side fits `max_side_px`
/// (1 when even one pixel per cell does not fit), e.g. to keep ground.png near 800 px.
/// @throws std::invalid_argument when max_side_px < 1.
[[nodiscard]] int fit_pixels_per_cell(const GridGeometry& geometry, int max_side_px);

struct MapStyle {
  std::string title;        ///< drawn above the map; empty: none
  int pixels_per_cell = 6;  ///< [1, 64]
  bool axes = true;         ///< world x / y ticks and labels [m] along the bottom and left
  bool colorbar = true;     ///< colour bar (with a "no data" swatch) on the right
};

/// A titled map with world-coordinate axes [m] and a labelled colour bar (`ground.png`).
[[nodiscard]] cv::Mat draw_height_map(const Grid<float>& grid,
                                      const ColorScale& scale,
                                      const MapStyle& style = {});

/// A vertical colour bar `height` px high: max at the top, ticks labelled in display units
/// (value * display_factor), the scale's label written vertically, and a "no data" swatch below.
/// @throws std::invalid_argument when height < 80.
[[nodiscard]] cv::Mat draw_colorbar(const ColorScale& scale, int height);

/// A path in world x, y [m], e.g. a logged vehicle trajectory.
struct Route {
  std::string name;
  std::vector<Eigen::Vector2d> points;
  std::optional<cv::Scalar> color;  ///< BGR; unset: palette_color(index in the route list)
};

/// A labelled circle in the world, e.g. a hazard.
struct Marker {
  Eigen::Vector2d position = Eigen::Vector2d::Zero();  ///< world x, y [m]
  std::string label;
  double radius = 0.6;  ///< [m]
};

/// draw_height_map plus routes (polylines with a white halo, a dot at the start) and markers.
/// Non-finite route points break the line. A legend of route names is drawn in the top-left corner.
[[nodiscard]] cv::Mat draw_route_on_map(const Grid<float>& grid,
                                        const ColorScale& scale,
                                        const std::vector<Route>& routes,
                                        const std::vector<Marker>& markers,
                                        const MapStyle& style = {});

// ---- line plots --------------------------------------------------------------------------

/// Distinct, colour-blind-friendly colours (Tableau 10, BGR), cycling.
[[nodiscard]] cv::Scalar palette_color(std::size_t index);

struct Series {
  std::string name;
  std::vector<double> x, y;         ///< same length; non-finite points break the line
  std::optional<cv::Scalar> color;  ///< BGR; unset: palette_color(index in the series list)
  int thickness = 2;                ///< [1, 10] px
};

/// A shaded band x0 <= x <= x1 across the plot (e.g. a hazard), labelled at its top.
struct Interval {
  double x0 = 0.0;
  double x1 = 0.0;
  std::string label;
};

/// A horizontal dashed line (e.g. the acceleration limit a_max), labelled at its right end.
struct ReferenceLine {
  double y = 0.0;
  std::string label;
};

struct PlotOptions {
  std::string title;
  std::string xlabel;
  std::string ylabel;
  cv::Size size{1600, 520};            ///< whole image [px], at least 240 x 160
  double max_filter_window = 0.0;      ///< > 0: draw max_filter(x, y, window) of each series
  std::optional<double> y_min, y_max;  ///< unset: from the data (and reference lines)
  bool include_zero = false;           ///< make the automatic y range include 0
  std::vector<ReferenceLine> reference_lines;
  std::string interval_legend = "hazard";  ///< legend entry for the shaded bands; empty: none
};

/// Running maximum of y over the centred window |x_j - x_i| <= window / 2, ignoring non-finite y
/// (NaN where the window holds none, and where x_i is not finite). window == 0 returns y.
/// @throws std::invalid_argument when the sizes differ, window < 0 or not finite, or the finite x
/// are not non-decreasing.
[[nodiscard]] std::vector<double> max_filter(const std::vector<double>& x,
                                             const std::vector<double>& y,
                                             double window);

/// Line plot with axes, ticks, grid lines, a legend row under the title, shaded intervals (labels
/// in up to three rows above the plot; a label with no room left is left out) and reference lines.
/// Empty series and series without a finite point are listed in the legend as
/// "(no data)" and not drawn; when nothing at all is finite the axes span [0, 1] and the plot says
/// "no data". Intervals with non-finite ends are skipped.
/// @throws std::invalid_argument when a series' x and y sizes differ, a thickness is outside
/// [1, 10], size is too small, y_min >= y_max, or max filtering fails (see max_filter).
[[nodiscard]] cv::Mat draw_line_plot(const std::vector<Series>& series,
                                     const std::vector<Interval>& intervals,
                                     const PlotOptions& options);

// ---- composition -----------------------------------------------------------------------------

enum class Align { kStart, kCenter, kEnd };

/// Stacks CV_8UC3 images top to bottom (left to right), `gap` px apart, on white; each image is
/// aligned across (left / centre / right, or top / centre / bottom). Empty images are skipped.
/// @throws std::invalid_argument for an image that is not CV_8UC3, or gap < 0.
[[nodiscard]] cv::Mat stack_vertical(const std::vector<cv::Mat>& images,
                                     int gap = 10,
                                     Align align = Align::kCenter);
[[nodiscard]] cv::Mat stack_horizontal(const std::vector<cv::Mat>& images,
                                       int gap = 10,
                                       Align align = Align::kCenter);

/// `image` with a centred title line above it (Hershey simplex at `font_scale`).
[[nodiscard]] cv::Mat add_title(const cv::Mat& image,
                                const std::string& title,
                                double font_scale = 0.9);

// ---- the paper's figures --------------------------------------------------------------------

/// One map of a figure: a method's name and its grid.
struct Panel {
  std::string title;
  Grid<float> grid;
};

struct Figure5Options {
  std::string title = "Ground height: truth, estimates and errors";
  int max_width = 2000;            ///< [px]; cells get the largest whole pixel size that fits
  bool detrend = false;            ///< subtract fit_quadratic_surface(truth) from truth and maps
  double display_factor = 1000.0;  ///< heights and errors shown in mm ...
  std::string unit = "mm";         ///< ... with this unit name
  ColorMap height_map = ColorMap::kViridis;
  double height_lo_pct = 1.0;  ///< height scale: percentiles of the truth's finite cells
  double height_hi_pct = 99.0;
  double error_pct = 98.0;            ///< error scale: +-(this percentile of |error|), all panels
  std::optional<double> error_limit;  ///< fixed symmetric error limit [m] instead
  bool show_rmse = true;  ///< append ", RMSE <v> <unit>" (finite cells of each error map)
};

/// The paper's Figure 5: the truth large on top, then a row with each method's map, then a row
/// with each method's error map (estimate - truth, diverging, symmetric limits); one colour bar
/// per row. `errors` may be empty: then errors[i] = subtract(maps[i].grid, truth) titled
/// "<map title> error". The RMSE shown is over the finite cells of each error map, so mask cells
/// you do not want counted (set them NaN) before calling.
/// @throws std::invalid_argument when a map or error grid's geometry differs from the truth's,
/// errors is neither empty nor maps.size() long, or detrending has fewer than 6 truth cells.
[[nodiscard]] cv::Mat compose_figure5(const Grid<float>& truth,
                                      const std::vector<Panel>& maps,
                                      const std::vector<Panel>& errors = {},
                                      const Figure5Options& options = {});

struct Figure6Options {
  PlotOptions plot;  ///< the acceleration plot (its size sets the figure width)
  std::string map_title = "Routes over the height map";
  std::optional<ColorScale> map_scale;  ///< unset: robust_scale(map, 1, 99) in mm
  std::string title = "Vertical acceleration along the route";
};

/// The paper's Figure 6: a line plot of each run (e.g. vertical acceleration [m/s^2] against
/// distance [m]) with hazard intervals, above a panel with the routes drawn over a height map.
/// Series and routes with unset colours get palette_color(i), so run i matches route i.
[[nodiscard]] cv::Mat compose_figure6(const std::vector<Series>& runs,
                                      const std::vector<Interval>& hazards,
                                      const Grid<float>& map,
                                      const std::vector<Route>& routes,
                                      const std::vector<Marker>& markers,
                                      const Figure6Options& options = {});

}  // namespace undergrowth::render
