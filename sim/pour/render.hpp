// Side-view rendering of the pouring scene (PNG files written by libpng, atomically) and a
// mass-versus-time plot. The view is the world x-z plane: particles as discs
// coloured by speed, containers as their y = 0 cross-section outlines, the table as a line.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "shared/error.hpp"
#include "sim/pour/pour_scene.hpp"

namespace sai::sim::pour {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
};

class Image {
 public:
  Image(int width, int height, Rgb background);
  int width() const { return w_; }
  int height() const { return h_; }
  void set(int x, int y, Rgb c);
  Rgb get(int x, int y) const;
  void line(double x0, double y0, double x1, double y1, Rgb c, int thickness = 1);
  void disc(double cx, double cy, double radius, Rgb c);
  void rect(int x0, int y0, int x1, int y1, Rgb c);
  Result<void> write_png(const std::filesystem::path& file) const;

 private:
  int w_, h_;
  std::vector<std::uint8_t> px_;
};

// Frame of the scene, 480 x 360 px, x in [-0.12, 0.20] m, z in [-0.01, 0.23] m.
Image render_side_view(const PourScene& scene);

struct PlotSeries {
  std::string name;
  std::vector<std::pair<double, double>> points;  // (t s, grams)
  Rgb color;
};
// Axes with 1 s / 50 g grid lines; a legend of coloured boxes (names go to the caller's text).
Image plot_series(const std::vector<PlotSeries>& series, double t_max, double g_max);
Rgb series_color(int index);

}  // namespace sai::sim::pour
