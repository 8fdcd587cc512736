// The one reader of demonstration CSVs (the letters2d format, ../shared/data/letters2d/README.md):
// a header naming the columns, at least demo,t,x,y (z optional, other columns ignored), then one
// row per sample. Used by sai-skills (host/skill/demo_io) and saictl stream (tools/client).
//
// Promises: columns are found by their header name, in any order; every needed cell must be a
// finite number, else the error names the file, the line and the text; samples are grouped by
// demo id (rounded to an integer, ascending) and ordered by t within a demo (stable); blank lines
// (also "\r") are skipped; trailing spaces and '\r' of cells are ignored.
#pragma once

#include <array>
#include <filesystem>
#include <map>
#include <vector>

#include "shared/error.hpp"

namespace sai::io {

struct DemoSample {
  double t = 0.0;             // the file's t column (letters2d: sample index, dt 0.01 s)
  std::array<double, 3> p{};  // x, y and (dim 3) z; z = 0 when the file has none
};

struct DemoCsv {
  int dim = 2;                                    // 3 when the header has z
  std::map<long, std::vector<DemoSample>> demos;  // demo id -> samples ordered by t
};

// True when the file's first line is such a header (it has demo, t, x and y).
bool is_demo_csv(const std::filesystem::path& file);

Result<DemoCsv> read_demo_csv(const std::filesystem::path& file);

}  // namespace sai::io
