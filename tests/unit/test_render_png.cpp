// sim/pour/render: PNGs come from libpng (issue 19 §4): what Image holds is what a PNG decoder
// (libpng's reader) reads back pixel for pixel, the data is really compressed, and a file that
// cannot be written is an error naming it (the target is left alone).
#include <png.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <vector>

#include "sim/pour/render.hpp"
#include "support/temp_dir.hpp"

namespace {

using namespace sai::sim::pour;

class RenderPng : public sai::test::TempDirTest {
 protected:
  RenderPng() : TempDirTest("render_png") {}
};

TEST_F(RenderPng, WhatIsDrawnIsWhatADecoderReadsBack) {
  std::filesystem::create_directories(dir_);
  Image img(97, 61, {250, 250, 245});
  img.line(0, 0, 96, 60, {200, 10, 10}, 2);
  img.disc(40, 30, 9.5, {10, 120, 200});
  img.rect(80, 5, 90, 50, {60, 160, 60});
  for (int x = 0; x < 97; ++x)
    img.set(x, 60, {static_cast<std::uint8_t>(x), 7, static_cast<std::uint8_t>(255 - x)});
  const auto file = dir_ / "a.png";
  ASSERT_TRUE(img.write_png(file).has_value());

  png_image in{};
  in.version = PNG_IMAGE_VERSION;
  ASSERT_TRUE(png_image_begin_read_from_file(&in, file.c_str())) << in.message;
  EXPECT_EQ(in.width, 97u);
  EXPECT_EQ(in.height, 61u);
  in.format = PNG_FORMAT_RGB;
  std::vector<std::uint8_t> px(PNG_IMAGE_SIZE(in));
  ASSERT_TRUE(png_image_finish_read(&in, nullptr, px.data(), 0, nullptr)) << in.message;
  int diff = 0;
  for (int y = 0; y < 61; ++y) {
    for (int x = 0; x < 97; ++x) {
      const Rgb c = img.get(x, y);
      const std::size_t i = static_cast<std::size_t>(3 * (y * 97 + x));
      diff += (px[i] != c.r) + (px[i + 1] != c.g) + (px[i + 2] != c.b);
    }
  }
  EXPECT_EQ(diff, 0);
  // Deflate really compresses (the old encoder stored the rows: > 3 * 97 * 61 bytes).
  EXPECT_LT(std::filesystem::file_size(file), 3u * 97u * 61u / 2u);
}

TEST_F(RenderPng, AnUnwritableTargetIsAnErrorNamingTheFile) {
  Image img(4, 4, {0, 0, 0});
  auto r = img.write_png(dir_ / "no" / "such" / "folder.png");
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("folder.png"), std::string::npos) << r.error().message;
}

}  // namespace
