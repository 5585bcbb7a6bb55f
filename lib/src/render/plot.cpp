// Line plots of error curves (render/stick_figure.hpp).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "canvas.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/render/stick_figure.hpp"

namespace stylecast::render {
namespace {

using detail::Canvas;

constexpr double kPi = 3.14159265358979323846;

// Matplotlib's "tab10": distinct and readable for the usual colour-vision deficiencies.
constexpr std::array<Rgb, 8> kSeriesColours = {{{0.122, 0.467, 0.706},
                                                {1.000, 0.498, 0.055},
                                                {0.173, 0.627, 0.173},
                                                {0.839, 0.153, 0.157},
                                                {0.580, 0.404, 0.741},
                                                {0.549, 0.337, 0.294},
                                                {0.890, 0.467, 0.761},
                                                {0.498, 0.498, 0.498}}};

/// Round tick spacing (1, 2 or 5 times a power of ten) giving about `target` intervals.
double nice_step(double range, int target) {
  const double raw = range / target;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double n = raw / magnitude;
  return (n < 1.5 ? 1.0 : n < 3.0 ? 2.0 : n < 7.0 ? 5.0 : 10.0) * magnitude;
}

struct Axis {
  double lo = 0.0, hi = 1.0, step = 0.2;
  int decimals = 1;
};

Axis make_axis(double lo, double hi, int target) {
  if (!(hi > lo)) {  // one value: a unit-wide window around it
    const double pad = lo == 0.0 ? 1.0 : 0.5 * std::abs(lo);
    lo -= pad;
    hi += pad;
  }
  Axis a;
  a.step = nice_step(hi - lo, target);
  a.lo = std::floor(lo / a.step + 1e-9) * a.step;
  a.hi = std::ceil(hi / a.step - 1e-9) * a.step;
  a.decimals = std::max(0, static_cast<int>(-std::floor(std::log10(a.step) + 1e-9)));
  return a;
}

std::string tick_text(double v, int decimals) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, std::abs(v) < 1e-12 ? 0.0 : v);
  return buffer;
}

}  // namespace

void plot_error_curves(const std::vector<PlotSeries>& series, const PlotOptions& options,
                       const std::filesystem::path& png_path) {
  if (series.empty()) throw InputError("plot", "no series to plot");
  if (options.width_px < 200 || options.height_px < 150 || options.width_px > 8000 || options.height_px > 8000)
    throw InputError("plot", "image size must be between 200x150 and 8000x8000 pixels");
  double x_lo = std::numeric_limits<double>::infinity(), x_hi = -x_lo, y_lo = x_lo, y_hi = -x_lo;
  for (const PlotSeries& s : series) {
    if (s.x.empty()) throw InputError("plot", "series '" + s.name + "' has no points");
    if (s.x.size() != s.y.size())
      throw InputError("plot", "series '" + s.name + "' has " + std::to_string(s.x.size()) + " x values and " +
                                   std::to_string(s.y.size()) + " y values");
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i])) throw InputError("plot", "series '" + s.name + "': x value is not finite");
      if (!std::isfinite(s.y[i])) continue;
      x_lo = std::min(x_lo, s.x[i]);
      x_hi = std::max(x_hi, s.x[i]);
      y_lo = std::min(y_lo, s.y[i]);
      y_hi = std::max(y_hi, s.y[i]);
    }
  }
  if (!std::isfinite(y_lo)) throw InputError("plot", "no finite value to plot");
  if (options.y_from_zero) y_lo = std::min(y_lo, 0.0);
  const Axis xa = make_axis(x_lo, x_hi, 8);
  const Axis ya = make_axis(y_lo, y_hi, 6);

  Canvas canvas(options.width_px, options.height_px);
  cairo_t* cr = canvas.cr();
  const Rgb ink{0.15, 0.15, 0.15};

  // Plot area: room for the title, tick labels and axis labels.
  canvas.set_font(12.0);
  double y_tick_width = 0.0;
  for (double v = ya.lo; v <= ya.hi + 0.5 * ya.step; v += ya.step)
    y_tick_width = std::max(y_tick_width, canvas.text_width(tick_text(v, ya.decimals)));
  const double left = 18.0 + (options.y_label.empty() ? 0.0 : 22.0) + y_tick_width + 8.0;
  const double right = options.width_px - 20.0;
  const double top = options.title.empty() ? 20.0 : 46.0;
  const double bottom = options.height_px - (options.x_label.empty() ? 34.0 : 56.0);
  // Values map 8 px inside the frame: markers at the ends of an axis stay whole.
  constexpr double kInset = 8.0;
  auto px = [&](double x) { return left + kInset + (x - xa.lo) / (xa.hi - xa.lo) * (right - left - 2 * kInset); };
  auto py = [&](double y) { return bottom - kInset - (y - ya.lo) / (ya.hi - ya.lo) * (bottom - top - 2 * kInset); };

  if (!options.title.empty()) {
    canvas.set_colour(ink);
    canvas.set_font(15.0, true);
    canvas.text(options.title, (left + right) / 2.0, 24.0, 0.5);
  }

  // Grid and ticks.
  canvas.set_font(12.0);
  cairo_set_line_width(cr, 1.0);
  for (double v = ya.lo; v <= ya.hi + 0.5 * ya.step; v += ya.step) {
    const double y = std::round(py(v)) + 0.5;
    canvas.set_colour({0.9, 0.9, 0.9});
    canvas.line(left, y, right, y);
    canvas.set_colour(ink);
    canvas.line(left - 5.0, y, left, y);
    canvas.text(tick_text(v, ya.decimals), left - 8.0, y, 1.0);
  }
  for (double v = xa.lo; v <= xa.hi + 0.5 * xa.step; v += xa.step) {
    const double x = std::round(px(v)) + 0.5;
    canvas.set_colour({0.9, 0.9, 0.9});
    canvas.line(x, top, x, bottom);
    canvas.set_colour(ink);
    canvas.line(x, bottom, x, bottom + 5.0);
    canvas.text(tick_text(v, xa.decimals), x, bottom + 16.0, 0.5);
  }
  canvas.set_colour(ink);
  cairo_rectangle(cr, std::round(left) + 0.5, std::round(top) + 0.5, std::round(right - left),
                  std::round(bottom - top));
  cairo_stroke(cr);

  canvas.set_font(13.0);
  if (!options.x_label.empty()) canvas.text(options.x_label, (left + right) / 2.0, bottom + 40.0, 0.5);
  if (!options.y_label.empty()) {
    cairo_save(cr);
    cairo_translate(cr, 22.0, (top + bottom) / 2.0);
    cairo_rotate(cr, -kPi / 2.0);
    canvas.text(options.y_label, 0.0, 0.0, 0.5);
    cairo_restore(cr);
  }

  // Curves, clipped to the plot area.
  cairo_save(cr);
  cairo_rectangle(cr, left, top, right - left, bottom - top);
  cairo_clip(cr);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  for (std::size_t k = 0; k < series.size(); ++k) {
    const PlotSeries& s = series[k];
    canvas.set_colour(kSeriesColours[k % kSeriesColours.size()]);
    cairo_set_line_width(cr, 2.2);
    bool pen_down = false;
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.y[i])) {
        pen_down = false;
        continue;
      }
      if (pen_down)
        cairo_line_to(cr, px(s.x[i]), py(s.y[i]));
      else
        cairo_move_to(cr, px(s.x[i]), py(s.y[i]));
      pen_down = true;
    }
    cairo_stroke(cr);
    for (std::size_t i = 0; i < s.x.size(); ++i)
      if (std::isfinite(s.y[i])) {
        cairo_new_sub_path(cr);
        cairo_arc(cr, px(s.x[i]), py(s.y[i]), 3.5, 0.0, 2.0 * kPi);
      }
    cairo_fill(cr);
  }
  cairo_restore(cr);

  // Legend, top left inside the plot (error curves rise with the horizon).
  canvas.set_font(12.5);
  double legend_width = 0.0;
  for (const PlotSeries& s : series) legend_width = std::max(legend_width, canvas.text_width(s.name));
  constexpr double kLine = 18.0;
  const double box_x = left + 10.0, box_y = top + 10.0;
  const double box_w = legend_width + 24.0 + 22.0, box_h = series.size() * kLine + 10.0;
  cairo_rectangle(cr, box_x, box_y, box_w, box_h);
  canvas.set_colour({1.0, 1.0, 1.0});
  cairo_fill_preserve(cr);
  canvas.set_colour({0.75, 0.75, 0.75});
  cairo_set_line_width(cr, 1.0);
  cairo_stroke(cr);
  for (std::size_t k = 0; k < series.size(); ++k) {
    const double y = box_y + 5.0 + (k + 0.5) * kLine;
    canvas.set_colour(kSeriesColours[k % kSeriesColours.size()]);
    cairo_set_line_width(cr, 2.2);
    canvas.line(box_x + 8.0, y, box_x + 28.0, y);
    cairo_arc(cr, box_x + 18.0, y, 3.5, 0.0, 2.0 * kPi);
    cairo_fill(cr);
    canvas.set_colour(ink);
    canvas.text(series[k].name, box_x + 36.0, y);
  }
  canvas.write_png(png_path);
}

}  // namespace stylecast::render
