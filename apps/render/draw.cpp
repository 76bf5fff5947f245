// SPDX-License-Identifier: BSD-3-Clause
// Text, ticks, framing of map rasters, colour bars, stacking.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "render/draw_detail.hpp"
#include "render/render.hpp"

namespace undergrowth::render {

namespace detail {

namespace {
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr int kTickLength = 5;
}  // namespace

cv::Size text_size(const std::string& text, const TextStyle& style) {
  int baseline = 0;
  const cv::Size s = cv::getTextSize(text, kFont, style.scale, style.thickness, &baseline);
  return {s.width, s.height + baseline};
}

void put_text(cv::Mat& image,
              const std::string& text,
              cv::Point anchor,
              const TextStyle& style,
              HAlign h,
              VAlign v) {
  if (text.empty()) return;
  int baseline = 0;
  const cv::Size s = cv::getTextSize(text, kFont, style.scale, style.thickness, &baseline);
  int x = anchor.x;
  if (h == HAlign::kCenter) x -= s.width / 2;
  if (h == HAlign::kRight) x -= s.width;
  // org is the baseline's left end; the box spans [org.y - s.height, org.y + baseline].
  int y = anchor.y;
  if (v == VAlign::kTop) y += s.height;
  if (v == VAlign::kMiddle) y += (s.height - baseline) / 2;
  if (v == VAlign::kBottom) y -= baseline;
  cv::putText(image, text, {x, y}, kFont, style.scale, style.color, style.thickness, cv::LINE_AA);
}

void put_text_vertical(cv::Mat& image,
                       const std::string& text,
                       cv::Point center,
                       const TextStyle& requested,
                       int max_length) {
  if (text.empty()) return;
  TextStyle style = requested;
  if (max_length > 0) {
    const int natural = text_size(text, style).width;
    if (natural > max_length) style.scale = std::max(0.3, style.scale * max_length / natural);
  }
  const cv::Size s = text_size(text, style);
  // The text's box in the image: s.height wide, s.width tall, centred on `center`.
  const cv::Rect box(center.x - s.height / 2, center.y - s.width / 2, s.height, s.width);
  const cv::Rect inside = box & cv::Rect(0, 0, image.cols, image.rows);
  if (inside.empty()) return;
  // Draw horizontally on the rotated background, then rotate back, so any background works.
  cv::Mat patch = white(box.height, box.width);
  image(inside).copyTo(
      patch(cv::Rect(inside.x - box.x, inside.y - box.y, inside.width, inside.height)));
  cv::Mat rotated;
  cv::rotate(patch, rotated, cv::ROTATE_90_CLOCKWISE);
  put_text(rotated, text, {0, 0}, style, HAlign::kLeft, VAlign::kTop);
  cv::rotate(rotated, patch, cv::ROTATE_90_COUNTERCLOCKWISE);
  patch(cv::Rect(inside.x - box.x, inside.y - box.y, inside.width, inside.height))
      .copyTo(image(inside));
}

double nice_step(double lo, double hi, int target) {
  const double range = hi - lo;
  const double raw = range / std::max(target, 1);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double norm = raw / mag;
  double nice = 10.0;
  if (norm < 1.5) {
    nice = 1.0;
  } else if (norm < 3.0) {
    nice = 2.0;
  } else if (norm < 7.0) {
    nice = 5.0;
  }
  return nice * mag;
}

std::vector<double> nice_ticks(double lo, double hi, int target) {
  std::vector<double> ticks;
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi)) return ticks;
  const double step = nice_step(lo, hi, target);
  const double first = std::ceil(lo / step - 1e-9);
  for (double k = first;; k += 1.0) {
    double v = k * step;
    if (v > hi + 1e-9 * step) break;
    if (std::fabs(v) < 1e-9 * step) v = 0.0;
    ticks.push_back(v);
    if (ticks.size() > 1000) break;  // guard against a pathological range
  }
  return ticks;
}

std::string format_fixed(double value, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", std::clamp(decimals, 0, 12), value);
  std::string s(buf);
  if (s.find_first_not_of("-0.") == std::string::npos && s.front() == '-') s.erase(0, 1);
  return s;
}

std::string format_tick(double value, double step) {
  const int decimals = std::max(0, -static_cast<int>(std::floor(std::log10(step) + 1e-9)));
  return format_fixed(value, decimals);
}

cv::Mat white(int rows, int cols) {
  return cv::Mat(std::max(rows, 0), std::max(cols, 0), CV_8UC3, kWhite);
}

void blit(cv::Mat& dst, const cv::Mat& src, int x, int y) {
  const cv::Rect target = cv::Rect(x, y, src.cols, src.rows) & cv::Rect(0, 0, dst.cols, dst.rows);
  if (target.empty()) return;
  src(cv::Rect(target.x - x, target.y - y, target.width, target.height)).copyTo(dst(target));
}

void fill_rect_alpha(cv::Mat& image, cv::Rect rect, const cv::Scalar& color, double alpha) {
  const cv::Rect r = rect & cv::Rect(0, 0, image.cols, image.rows);
  if (r.empty()) return;
  cv::Mat roi = image(r);
  const cv::Mat solid(r.size(), image.type(), color);
  cv::addWeighted(solid, alpha, roi, 1.0 - alpha, 0.0, roi);
}

void require_bgr(const cv::Mat& image, const char* what) {
  if (image.empty() || image.type() != CV_8UC3) {
    throw std::invalid_argument(std::string(what) + ": images must be non-empty CV_8UC3");
  }
}

Framed frame_map(const cv::Mat& raster, const GridGeometry& g, const FrameOptions& options) {
  const double x0 = g.origin.x();
  const double x1 = x0 + g.cols * g.resolution;
  const double y0 = g.origin.y();
  const double y1 = y0 + g.rows * g.resolution;
  const std::vector<double> xt = nice_ticks(x0, x1, std::max(2, raster.cols / 90));
  const std::vector<double> yt = nice_ticks(y0, y1, std::max(2, raster.rows / 70));
  const double xs = xt.size() > 1 ? xt[1] - xt[0] : 1.0;
  const double ys = yt.size() > 1 ? yt[1] - yt[0] : 1.0;

  const int tick_h = text_size("0", kTickText).height;
  const int label_h = text_size("x [m]", kLabelText).height;
  int ytick_w = 0;
  for (const double v : yt)
    ytick_w = std::max(ytick_w, text_size(format_tick(v, ys), kTickText).width);

  int left = 8;
  if (options.y_axis) {
    left = kTickLength + 4 + (options.y_tick_labels ? ytick_w + 6 + label_h + 6 : 0);
    left = std::max(left, 10);
  }
  const int bottom = options.x_axis ? kTickLength + 4 + tick_h + 8 + label_h + 6 : 8;
  int right = 10;
  if (options.x_axis && !xt.empty()) {
    right = std::max(right, text_size(format_tick(xt.back(), xs), kTickText).width / 2 + 4);
  }
  // A title wider than the frame first shrinks (to scale 0.45), then widens the frame.
  TextStyle title_style = kTitleText;
  int title_w = 0;
  if (!options.title.empty()) {
    const int frame_w = left + raster.cols + right - 8;
    title_w = text_size(options.title, title_style).width;
    if (title_w > frame_w) {
      title_style.scale = std::max(0.45, title_style.scale * frame_w / title_w);
      title_w = text_size(options.title, title_style).width;
    }
    right += std::max(0, title_w - frame_w);
  }
  const int top = options.title.empty() ? 8 : text_size(options.title, title_style).height + 14;

  Framed out;
  out.image = white(top + raster.rows + bottom, left + raster.cols + right);
  out.plot = cv::Rect(left, top, raster.cols, raster.rows);
  raster.copyTo(out.image(out.plot));
  cv::rectangle(out.image, {left - 1, top - 1}, {left + raster.cols, top + raster.rows}, kAxis, 1);

  if (!options.title.empty()) {
    const int cx = std::clamp(left + raster.cols / 2, 4 + title_w / 2,
                              std::max(4 + title_w / 2, out.image.cols - 4 - title_w / 2));
    put_text(out.image, options.title, {cx, 6}, title_style, HAlign::kCenter, VAlign::kTop);
  }
  const double sx = raster.cols / (x1 - x0);
  const double sy = raster.rows / (y1 - y0);
  if (options.x_axis) {
    const int base = top + raster.rows;
    for (const double v : xt) {
      const int px = left + static_cast<int>(std::lround((v - x0) * sx));
      cv::line(out.image, {px, base}, {px, base + kTickLength}, kAxis, 1);
      put_text(out.image, format_tick(v, xs), {px, base + kTickLength + 4}, kTickText,
               HAlign::kCenter, VAlign::kTop);
    }
    put_text(out.image, "x [m]", {left + raster.cols / 2, base + kTickLength + 4 + tick_h + 8},
             kLabelText, HAlign::kCenter, VAlign::kTop);
  }
  if (options.y_axis) {
    for (const double v : yt) {
      const int py = top + raster.rows - static_cast<int>(std::lround((v - y0) * sy));
      cv::line(out.image, {left - 1 - kTickLength, py}, {left - 1, py}, kAxis, 1);
      if (options.y_tick_labels) {
        put_text(out.image, format_tick(v, ys), {left - kTickLength - 4, py}, kTickText,
                 HAlign::kRight, VAlign::kMiddle);
      }
    }
    if (options.y_tick_labels) {
      put_text_vertical(out.image, "y [m]", {6 + label_h / 2, top + raster.rows / 2}, kLabelText,
                        raster.rows + 20);
    }
  }
  return out;
}

cv::Mat colorbar_image(
    const ColorScale& scale, int bar_height, int pad_top, int pad_bottom, bool nan_swatch) {
  scale.validate();
  if (bar_height < 20) {
    throw std::invalid_argument("draw_colorbar: bar height must be >= 20 px, got " +
                                std::to_string(bar_height));
  }
  constexpr int kBarWidth = 22;
  constexpr int kLeft = 8;
  const double f = scale.display_factor;
  const std::vector<double> ticks =
      nice_ticks(scale.min * f, scale.max * f, std::max(4, bar_height / 70));
  const double step =
      ticks.size() > 1 ? ticks[1] - ticks[0] : nice_step(scale.min * f, scale.max * f, 4);
  int tick_w = 0;
  for (const double v : ticks)
    tick_w = std::max(tick_w, text_size(format_tick(v, step), kTickText).width);
  const int label_h = text_size(scale.label.empty() ? "x" : scale.label, kLabelText).height;
  const int swatch_w = nan_swatch ? text_size("no data", kTickText).width + 20 : 0;
  int width =
      kLeft + kBarWidth + kTickLength + 4 + tick_w + 8 + (scale.label.empty() ? 0 : label_h + 6);
  width = std::max(width, kLeft + swatch_w + 4);

  cv::Mat image = white(pad_top + bar_height + pad_bottom, width);
  for (int r = 0; r < bar_height; ++r) {
    const double t = bar_height == 1 ? 1.0 : 1.0 - static_cast<double>(r) / (bar_height - 1);
    const cv::Vec3b c = colormap_color(scale.map, t);
    cv::line(image, {kLeft, pad_top + r}, {kLeft + kBarWidth - 1, pad_top + r},
             cv::Scalar(c[0], c[1], c[2]), 1);
  }
  cv::rectangle(image, {kLeft - 1, pad_top - 1}, {kLeft + kBarWidth, pad_top + bar_height}, kAxis,
                1);
  const double lo = scale.min * f;
  const double hi = scale.max * f;
  for (const double v : ticks) {
    const int py = pad_top + static_cast<int>(std::lround((hi - v) / (hi - lo) * (bar_height - 1)));
    cv::line(image, {kLeft + kBarWidth, py}, {kLeft + kBarWidth + kTickLength, py}, kAxis, 1);
    put_text(image, format_tick(v, step), {kLeft + kBarWidth + kTickLength + 4, py}, kTickText,
             HAlign::kLeft, VAlign::kMiddle);
  }
  if (!scale.label.empty()) {
    put_text_vertical(image, scale.label, {width - 6 - label_h / 2, pad_top + bar_height / 2},
                      kLabelText, pad_top + bar_height + pad_bottom / 2);
  }
  if (nan_swatch && pad_bottom >= 30) {
    const int y = pad_top + bar_height + 14;
    const int side = 14;
    for (int py = 0; py < side; ++py) {
      for (int px = 0; px < side; ++px) {
        const bool dark = ((px / (side / 2)) + (py / (side / 2))) % 2 == 1;
        image.at<cv::Vec3b>(y + py, kLeft + px) = dark ? kNanDark : kNanLight;
      }
    }
    cv::rectangle(image, {kLeft - 1, y - 1}, {kLeft + side, y + side}, kAxis, 1);
    put_text(image, "no data", {kLeft + side + 6, y + side / 2}, kTickText, HAlign::kLeft,
             VAlign::kMiddle);
  }
  return image;
}

Framed attach_colorbar(const Framed& framed, const ColorScale& scale, int gap) {
  // Level with the raster, but never too short to read (very flat rasters).
  const cv::Mat bar = colorbar_image(scale, std::max(framed.plot.height, 80), kColorbarPadTop,
                                     kColorbarPadBottom, true);
  const int bar_y = framed.plot.y - kColorbarPadTop;
  const int shift = std::max(0, -bar_y);  // move the map down if the bar would stick out on top
  Framed out;
  const int height = std::max(framed.image.rows + shift, bar_y + shift + bar.rows);
  out.image = white(height, framed.image.cols + gap + bar.cols);
  blit(out.image, framed.image, 0, shift);
  blit(out.image, bar, framed.image.cols + gap, bar_y + shift);
  out.plot = framed.plot + cv::Point(0, shift);
  return out;
}

}  // namespace detail

cv::Mat draw_colorbar(const ColorScale& scale, int height) {
  if (height < 80) {
    throw std::invalid_argument("draw_colorbar: height must be >= 80 px, got " +
                                std::to_string(height));
  }
  return detail::colorbar_image(scale,
                                height - detail::kColorbarPadTop - detail::kColorbarPadBottom,
                                detail::kColorbarPadTop, detail::kColorbarPadBottom, true);
}

namespace {

cv::Mat stack(const std::vector<cv::Mat>& images, int gap, Align align, bool vertical) {
  if (gap < 0) throw std::invalid_argument("render::stack: gap must be >= 0");
  int along = 0;
  int across = 0;
  int count = 0;
  for (const cv::Mat& m : images) {
    if (m.empty()) continue;
    detail::require_bgr(m, "render::stack");
    along += (vertical ? m.rows : m.cols) + (count > 0 ? gap : 0);
    across = std::max(across, vertical ? m.cols : m.rows);
    ++count;
  }
  if (count == 0) return {};
  cv::Mat out = vertical ? detail::white(along, across) : detail::white(across, along);
  int pos = 0;
  for (const cv::Mat& m : images) {
    if (m.empty()) continue;
    const int size = vertical ? m.cols : m.rows;
    int offset = 0;
    if (align == Align::kCenter) offset = (across - size) / 2;
    if (align == Align::kEnd) offset = across - size;
    if (vertical) {
      detail::blit(out, m, offset, pos);
      pos += m.rows + gap;
    } else {
      detail::blit(out, m, pos, offset);
      pos += m.cols + gap;
    }
  }
  return out;
}

}  // namespace

cv::Mat stack_vertical(const std::vector<cv::Mat>& images, int gap, Align align) {
  return stack(images, gap, align, true);
}

cv::Mat stack_horizontal(const std::vector<cv::Mat>& images, int gap, Align align) {
  return stack(images, gap, align, false);
}

cv::Mat add_title(const cv::Mat& image, const std::string& title, double font_scale) {
  detail::require_bgr(image, "render::add_title");
  if (title.empty()) return image.clone();
  detail::TextStyle style = detail::kFigureTitleText;
  style.scale = font_scale;
  style.thickness = font_scale >= 0.8 ? 2 : 1;
  const cv::Size s = detail::text_size(title, style);
  const int top = s.height + 20;
  cv::Mat out = detail::white(image.rows + top, std::max(image.cols, s.width + 20));
  detail::blit(out, image, (out.cols - image.cols) / 2, top);
  detail::put_text(out, title, {out.cols / 2, 10}, style, detail::HAlign::kCenter,
                   detail::VAlign::kTop);
  return out;
}

}  // namespace undergrowth::render
