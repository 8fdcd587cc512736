#include "sim/pour/render.hpp"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "shared/io/atomic_file.hpp"

namespace sai::sim::pour {

Image::Image(int width, int height, Rgb bg)
    : w_(width), h_(height), px_(static_cast<std::size_t>(width * height * 3)) {
  for (int i = 0; i < width * height; ++i) {
    px_[static_cast<std::size_t>(3 * i)] = bg.r;
    px_[static_cast<std::size_t>(3 * i + 1)] = bg.g;
    px_[static_cast<std::size_t>(3 * i + 2)] = bg.b;
  }
}

void Image::set(int x, int y, Rgb c) {
  if (x < 0 || y < 0 || x >= w_ || y >= h_) return;
  const std::size_t i = static_cast<std::size_t>(3 * (y * w_ + x));
  px_[i] = c.r, px_[i + 1] = c.g, px_[i + 2] = c.b;
}

Rgb Image::get(int x, int y) const {
  const std::size_t i = static_cast<std::size_t>(3 * (y * w_ + x));
  return {px_[i], px_[i + 1], px_[i + 2]};
}

void Image::line(double x0, double y0, double x1, double y1, Rgb c, int thickness) {
  const double len = std::hypot(x1 - x0, y1 - y0);
  const int n = std::max(1, static_cast<int>(std::ceil(len * 2)));
  for (int k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k) / n;
    const int x = static_cast<int>(std::lround(x0 + t * (x1 - x0)));
    const int y = static_cast<int>(std::lround(y0 + t * (y1 - y0)));
    for (int dy = 0; dy < thickness; ++dy)
      for (int dx = 0; dx < thickness; ++dx) set(x + dx - thickness / 2, y + dy - thickness / 2, c);
  }
}

void Image::disc(double cx, double cy, double radius, Rgb c) {
  const int x0 = static_cast<int>(std::floor(cx - radius)),
            x1 = static_cast<int>(std::ceil(cx + radius));
  const int y0 = static_cast<int>(std::floor(cy - radius)),
            y1 = static_cast<int>(std::ceil(cy + radius));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x)
      if ((x - cx) * (x - cx) + (y - cy) * (y - cy) <= radius * radius) set(x, y, c);
}

void Image::rect(int x0, int y0, int x1, int y1, Rgb c) {
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) set(x, y, c);
}

Result<void> Image::write_png(const std::filesystem::path& file) const {
  // libpng's simplified API: 8-bit RGB rows, zlib-compressed, CRCs by libpng.
  png_image img{};
  img.version = PNG_IMAGE_VERSION;
  img.width = static_cast<png_uint_32>(w_);
  img.height = static_cast<png_uint_32>(h_);
  img.format = PNG_FORMAT_RGB;
  png_alloc_size_t size = 0;
  if (!png_image_write_to_memory(&img, nullptr, &size, 0, px_.data(), 0, nullptr)) {
    return make_error(ErrorCode::kInternal, file.string() + ": libpng: " + img.message);
  }
  std::string out(size, '\0');
  if (!png_image_write_to_memory(&img, out.data(), &size, 0, px_.data(), 0, nullptr)) {
    return make_error(ErrorCode::kInternal, file.string() + ": libpng: " + img.message);
  }
  out.resize(size);
  png_image_free(&img);
  if (auto w = io::write_file_atomic(file, out); !w) {
    return make_error(w.error().code, file.string() + ": " + w.error().message);
  }
  return {};
}

Image render_side_view(const PourScene& scene) {
  const int w = 480, h = 360;
  const double xmin = -0.12, xmax = 0.20, zmin = -0.01;
  const double s = w / (xmax - xmin);
  auto px = [&](double x) { return (x - xmin) * s; };
  auto pz = [&](double z) { return h - 1 - (z - zmin) * s; };
  Image img(w, h, {250, 250, 245});
  img.line(0, pz(0.0), w - 1, pz(0.0), {120, 90, 60}, 2);
  const auto& solver = scene.solver();
  const double rpx = std::max(1.5, solver.particle_radius() * s);
  const auto& x = solver.positions();
  const auto& v = solver.velocities();
  // Draw back to front (by y) so the nearer particles are on top.
  std::vector<std::size_t> order(x.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return x[a].y > x[b].y; });
  for (std::size_t i : order) {
    const double sp = std::sqrt(v[i].x * v[i].x + v[i].y * v[i].y + v[i].z * v[i].z);
    const double t = std::min(1.0, sp / 1.5);
    const double depth = std::clamp(0.5 - x[i].y / 0.1, 0.0, 1.0);
    const Rgb c{static_cast<std::uint8_t>(30 + 200 * t),
                static_cast<std::uint8_t>(80 + 100 * t * depth),
                static_cast<std::uint8_t>(200 - 60 * t + 40 * depth)};
    img.disc(px(x[i].x), pz(x[i].z), rpx, c);
  }
  auto outline = [&](const liquid::ContainerShape& shape, const Eigen::Isometry3d& pose) {
    const auto& polys = shape.outlines();
    for (int side = 0; side < 2; ++side) {
      // +x side uses the spout section if there is one.
      const auto& poly = (side == 0 && polys.size() > 1) ? polys[1] : polys[0];
      const double sign = side == 0 ? 1.0 : -1.0;
      for (std::size_t i = 0; i < poly.size(); ++i) {
        const auto& a = poly[i];
        const auto& b = poly[(i + 1) % poly.size()];
        if (a.r == 0.0f && b.r == 0.0f) continue;
        const Eigen::Vector3d wa = pose * Eigen::Vector3d(sign * a.r, 0, a.z);
        const Eigen::Vector3d wb = pose * Eigen::Vector3d(sign * b.r, 0, b.z);
        img.line(px(wa.x()), pz(wa.z()), px(wb.x()), pz(wb.z()), {40, 40, 40}, 2);
      }
    }
  };
  outline(scene.source_shape(), scene.source_pose());
  outline(scene.receiver_shape(), scene.receiver_pose());
  // Fill bar of the receiver (measured grams) at the right edge, 1 px per 2 g.
  const double g = std::max(0.0, scene.measured_receiver_g());
  img.rect(w - 14, h - 1 - static_cast<int>(g / 2.0), w - 4, h - 1, {60, 160, 60});
  return img;
}

Rgb series_color(int index) {
  static const Rgb colors[] = {{31, 119, 180},  {255, 127, 14},  {44, 160, 44},
                               {214, 39, 40},   {148, 103, 189}, {140, 86, 75},
                               {227, 119, 194}, {127, 127, 127}, {188, 189, 34}};
  return colors[static_cast<std::size_t>(index) % 9];
}

Image plot_series(const std::vector<PlotSeries>& series, double t_max, double g_max) {
  const int w = 640, h = 400, ml = 50, mr = 20, mt = 20, mb = 40;
  Image img(w, h, {255, 255, 255});
  auto px = [&](double t) { return ml + t / t_max * (w - ml - mr); };
  auto py = [&](double g) { return h - mb - g / g_max * (h - mt - mb); };
  for (double t = 0; t <= t_max + 1e-9; t += 1.0)
    img.line(px(t), py(0), px(t), py(g_max), {225, 225, 225});
  for (double g = 0; g <= g_max + 1e-9; g += 50.0)
    img.line(px(0), py(g), px(t_max), py(g), {225, 225, 225});
  img.line(px(0), py(0), px(t_max), py(0), {0, 0, 0}, 2);
  img.line(px(0), py(0), px(0), py(g_max), {0, 0, 0}, 2);
  for (std::size_t k = 0; k < series.size(); ++k) {
    const auto& p = series[k].points;
    for (std::size_t i = 1; i < p.size(); ++i)
      img.line(px(p[i - 1].first), py(p[i - 1].second), px(p[i].first), py(p[i].second),
               series[k].color, 2);
    img.rect(ml + 10 + static_cast<int>(k) * 24, 4, ml + 26 + static_cast<int>(k) * 24, 14,
             series[k].color);
  }
  return img;
}

}  // namespace sai::sim::pour
