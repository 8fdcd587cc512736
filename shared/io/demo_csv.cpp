#include "shared/io/demo_csv.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

namespace sai::io {
namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
    out.push_back(cell);
  }
  return out;
}

struct Columns {
  int demo = -1, t = -1, x = -1, y = -1, z = -1;
  bool ok() const { return demo >= 0 && t >= 0 && x >= 0 && y >= 0; }
};

Columns columns(const std::string& header_line) {
  const auto header = split(header_line);
  auto col = [&](const char* name) {
    auto it = std::find(header.begin(), header.end(), name);
    return it == header.end() ? -1 : static_cast<int>(it - header.begin());
  };
  return {col("demo"), col("t"), col("x"), col("y"), col("z")};
}

}  // namespace

bool is_demo_csv(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::string header;
  return in && std::getline(in, header) && columns(header).ok();
}

Result<DemoCsv> read_demo_csv(const std::filesystem::path& file) {
  std::ifstream is(file);
  if (!is) {
    return make_error(ErrorCode::kNotFound,
                      "cannot open demonstration file '" + file.string() + "'");
  }
  std::string line;
  if (!std::getline(is, line)) {
    return make_error(ErrorCode::kParse,
                      file.string() + ": empty file; expected a header 'demo,t,x,y[,z],...'");
  }
  const Columns c = columns(line);
  if (!c.ok()) {
    return make_error(ErrorCode::kParse, file.string() + ": header '" + line +
                                             "' lacks one of demo,t,x,y (letters2d format)");
  }
  DemoCsv out;
  out.dim = c.z >= 0 ? 3 : 2;
  int line_no = 1;
  while (std::getline(is, line)) {
    ++line_no;
    if (line.empty() || line == "\r") continue;
    const auto cells = split(line);
    auto num = [&](int col, double& v) {
      if (col >= static_cast<int>(cells.size())) return false;
      const std::string& s = cells[static_cast<std::size_t>(col)];
      auto res = std::from_chars(s.data(), s.data() + s.size(), v);
      return res.ec == std::errc() && res.ptr == s.data() + s.size() && std::isfinite(v);
    };
    double demo = 0;
    DemoSample s;
    bool ok = num(c.demo, demo) && num(c.t, s.t) && num(c.x, s.p[0]) && num(c.y, s.p[1]);
    if (ok && out.dim == 3) ok = num(c.z, s.p[2]);
    if (!ok) {
      return make_error(ErrorCode::kParse, file.string() + ": line " + std::to_string(line_no) +
                                               ": expected finite numbers in demo,t,x,y" +
                                               (out.dim == 3 ? ",z" : "") + ", got '" + line + "'");
    }
    out.demos[std::lround(demo)].push_back(s);
  }
  for (auto& [id, samples] : out.demos) {
    std::stable_sort(samples.begin(), samples.end(),
                     [](const DemoSample& a, const DemoSample& b) { return a.t < b.t; });
  }
  if (out.demos.empty())
    return make_error(ErrorCode::kParse, file.string() + ": no samples after the header");
  return out;
}

}  // namespace sai::io
