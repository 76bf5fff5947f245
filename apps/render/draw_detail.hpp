// SPDX-License-Identifier: BSD-3-Clause
#pragma once

/// @file
/// Internal drawing helpers shared by the render sources: text, ticks, raster framing. Not API.

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "render/render.hpp"

namespace undergrowth::render::detail {

inline const cv::Scalar kWhite(255, 255, 255);
inline const cv::Scalar kBlack(0, 0, 0);
inline const cv::Scalar kText(30, 30, 30);
inline const cv::Scalar kAxis(80, 80, 80);
inline const cv::Scalar kGridLine(225, 225, 225);

struct TextStyle {
  double scale = 0.5;
  int thickness = 1;
  cv::Scalar color = kText;
};

// The house sizes (FONT_HERSHEY_SIMPLEX, anti-aliased).
inline const TextStyle kTickText{0.5, 1, kText};
inline const TextStyle kLabelText{0.55, 1, kText};
inline const TextStyle kTitleText{0.68, 1, cv::Scalar(0, 0, 0)};
inline const TextStyle kFigureTitleText{0.9, 2, cv::Scalar(0, 0, 0)};

enum class HAlign { kLeft, kCenter, kRight };
enum class VAlign { kTop, kMiddle, kBottom };

/// Width and full height (ascent + descent) of a text line [px].
cv::Size text_size(const std::string& text, const TextStyle& style);

/// Draws one line of text whose box is aligned to `anchor` as asked.
void put_text(cv::Mat& image,
              const std::string& text,
              cv::Point anchor,
              const TextStyle& style,
              HAlign h,
              VAlign v);

/// Draws text rotated 90 degrees counter-clockwise (reads bottom to top), its box centred on
/// `center`. max_length > 0: the font shrinks (down to scale 0.3) so the text fits that many px.
/// Parts outside the image are cut off.
void put_text_vertical(cv::Mat& image,
                       const std::string& text,
                       cv::Point center,
                       const TextStyle& style,
                       int max_length = 0);

/// "Nice" tick values (1, 2 or 5 times a power of ten apart) inside [lo, hi], about `target` of
/// them. lo < hi, both finite.
std::vector<double> nice_ticks(double lo, double hi, int target);

/// Tick step of nice_ticks(lo, hi, target).
double nice_step(double lo, double hi, int target);

/// A tick label with as many decimals as `step` needs.
std::string format_tick(double value, double step);

/// Fixed-point text with `decimals` decimals ("-0.0" printed as "0.0").
std::string format_fixed(double value, int decimals);

/// Copies `src` into `dst` with its top-left corner at (x, y); parts outside are cut off.
void blit(cv::Mat& dst, const cv::Mat& src, int x, int y);

/// A white CV_8UC3 image.
cv::Mat white(int rows, int cols);

/// Alpha-blends a filled rectangle (clipped to the image).
void fill_rect_alpha(cv::Mat& image, cv::Rect rect, const cv::Scalar& color, double alpha);

/// Colours cells onto an image of exactly `size` px (nearest neighbour; fractional scales allowed),
/// flipped so row 0 is at the bottom; unknown cells checkered.
cv::Mat rasterize_to_size(const Grid<float>& grid, const ColorScale& scale, cv::Size size);

/// cols * pixels_per_cell by rows * pixels_per_cell.
cv::Size raster_size(const GridGeometry& g, int pixels_per_cell);

/// A raster inside its frame: title above, optional world axes [m], border.
struct Framed {
  cv::Mat image;
  cv::Rect plot;  ///< where the raster sits inside `image`
};

struct FrameOptions {
  std::string title;
  bool x_axis = true;
  bool y_axis = true;
  bool y_tick_labels = true;  ///< false: ticks only (a row sharing the first panel's labels)
};

Framed frame_map(const cv::Mat& raster, const GridGeometry& g, const FrameOptions& options);

/// A colour bar whose bar is `bar_height` px and starts `pad_top` px below the image's top.
cv::Mat colorbar_image(
    const ColorScale& scale, int bar_height, int pad_top, int pad_bottom, bool nan_swatch);
inline constexpr int kColorbarPadTop = 10;
inline constexpr int kColorbarPadBottom = 44;

/// `framed` with a colour bar on its right, the bar's ends level with the raster's (the bar is at
/// least 80 px, so it may reach below a flat raster).
Framed attach_colorbar(const Framed& framed, const ColorScale& scale, int gap);

/// Same rows, cols, and (to 1e-6 of a cell) resolution and origin.
bool same_geometry(const GridGeometry& a, const GridGeometry& b);

/// Throws std::invalid_argument unless image is a non-empty CV_8UC3.
void require_bgr(const cv::Mat& image, const char* what);

}  // namespace undergrowth::render::detail
