#pragma once
// The cairo side of render/: an RGB image surface with its context, text helpers and PNG
// output. Private to lib/src/render.
#include <cairo.h>

#include <filesystem>
#include <string>

#include "stylecast/common/error.hpp"
#include "stylecast/render/stick_figure.hpp"

namespace stylecast::render::detail {

inline constexpr const char* kFontFamily = "sans-serif";

/// An opaque white image; owns the surface and the context.
class Canvas {
 public:
  Canvas(int width_px, int height_px)
      : surface_(cairo_image_surface_create(CAIRO_FORMAT_RGB24, width_px, height_px)), cr_(cairo_create(surface_)) {
    if (cairo_status(cr_) != CAIRO_STATUS_SUCCESS)
      throw InputError("render", std::string("cannot create a ") + std::to_string(width_px) + "x" +
                                     std::to_string(height_px) +
                                     " image: " + cairo_status_to_string(cairo_status(cr_)));
    set_colour(kBackgroundColour);
    cairo_paint(cr_);
  }
  ~Canvas() {
    cairo_destroy(cr_);
    cairo_surface_destroy(surface_);
  }
  Canvas(const Canvas&) = delete;
  Canvas& operator=(const Canvas&) = delete;

  cairo_t* cr() const { return cr_; }

  void set_colour(Rgb c) const { cairo_set_source_rgb(cr_, c.r, c.g, c.b); }

  void set_font(double size_px, bool bold = false) const {
    cairo_select_font_face(cr_, kFontFamily, CAIRO_FONT_SLANT_NORMAL,
                           bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr_, size_px);
    font_size_px_ = size_px;
  }

  /// Advance width of `text` in the current font.
  double text_width(const std::string& text) const {
    cairo_text_extents_t e;
    cairo_text_extents(cr_, text.c_str(), &e);
    return e.x_advance;
  }

  /// Draws `text` with its anchor at (x, y): align_x 0 left, 0.5 centred, 1 right; y is the
  /// vertical middle of capital letters.
  void text(const std::string& s, double x, double y, double align_x = 0.0) const {
    cairo_move_to(cr_, x - align_x * text_width(s), y + 0.36 * font_size_px_);  // cap height ~0.72 em
    cairo_show_text(cr_, s.c_str());
  }

  void line(double x0, double y0, double x1, double y1) const {
    cairo_move_to(cr_, x0, y0);
    cairo_line_to(cr_, x1, y1);
    cairo_stroke(cr_);
  }

  void write_png(const std::filesystem::path& path) const {
    cairo_surface_flush(surface_);
    const cairo_status_t status = cairo_surface_write_to_png(surface_, path.c_str());
    if (status != CAIRO_STATUS_SUCCESS)
      throw InputError(path.string(), std::string("cannot write the PNG: ") + cairo_status_to_string(status));
  }

 private:
  cairo_surface_t* surface_;
  cairo_t* cr_;
  mutable double font_size_px_ = 10.0;  // cairo state changes through const methods too
};

}  // namespace stylecast::render::detail
