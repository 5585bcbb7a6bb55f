// plot_error_curves: writes a PNG of the asked size with the curves on it; bad series are errors.
#include <cairo.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>

#include "stylecast/common/error.hpp"
#include "stylecast/render/stick_figure.hpp"

namespace stylecast::render {
namespace {

namespace fs = std::filesystem;

fs::path temp_png(const std::string& name) {
  return fs::temp_directory_path() / ("stylecast_plot_test_" + std::to_string(::getpid()) + "_" + name + ".png");
}

std::string error_of(const std::vector<PlotSeries>& series) {
  try {
    plot_error_curves(series, {}, temp_png("never"));
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(PlotErrorCurves, WritesAPngOfTheAskedSizeWithColouredCurves) {
  const fs::path png = temp_png("curves");
  PlotOptions options;
  options.title = "Human3.6M, 8 windows";
  options.x_label = "horizon (ms)";
  options.y_label = "mean Euler error (rad)";
  options.width_px = 640;
  options.height_px = 400;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  plot_error_curves({{"zero-velocity", {80, 160, 320, 400, 1000}, {0.39, 0.68, 0.99, 1.15, 1.68}},
                     {"model", {80, 160, 320, 400, 1000}, {0.28, 0.49, nan, 0.84, 1.30}}},
                    options, png);

  cairo_surface_t* sut = cairo_image_surface_create_from_png(png.c_str());
  ASSERT_EQ(cairo_surface_status(sut), CAIRO_STATUS_SUCCESS);
  EXPECT_EQ(cairo_image_surface_get_width(sut), 640);
  EXPECT_EQ(cairo_image_surface_get_height(sut), 400);
  // Saturated (curve) pixels: neither grey ink nor white.
  const unsigned char* data = cairo_image_surface_get_data(sut);
  const int stride = cairo_image_surface_get_stride(sut);
  int coloured = 0;
  for (int y = 0; y < 400; ++y)
    for (int x = 0; x < 640; ++x) {
      const auto px = *reinterpret_cast<const std::uint32_t*>(data + y * stride + 4 * x);
      const int r = (px >> 16) & 0xff, g = (px >> 8) & 0xff, b = px & 0xff;
      if (std::max({r, g, b}) - std::min({r, g, b}) > 80) ++coloured;
    }
  EXPECT_GT(coloured, 500);
  cairo_surface_destroy(sut);
  fs::remove(png);
}

TEST(PlotErrorCurves, BadSeriesAreClearErrors) {
  EXPECT_EQ(error_of({}), "plot: no series to plot");
  EXPECT_EQ(error_of({{"empty", {}, {}}}), "plot: series 'empty' has no points");
  EXPECT_EQ(error_of({{"short", {1, 2}, {1}}}), "plot: series 'short' has 2 x values and 1 y values");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(error_of({{"nan", {1}, {nan}}}), "plot: no finite value to plot");
}

}  // namespace
}  // namespace stylecast::render
