// Central finite differences for the gradient and Jacobian checks of the tests.
#pragma once

#include <cstddef>
#include <vector>

namespace sai::test {

// d f / d x_i at x by central differences; f: double(const std::vector<double>&).
template <class F>
double central_difference(F&& f, std::vector<double> x, std::size_t i, double h = 1e-6) {
  const double xi = x[i];
  x[i] = xi + h;
  const double fp = f(x);
  x[i] = xi - h;
  const double fm = f(x);
  return (fp - fm) / (2 * h);
}

// Column i of the Jacobian of a vector function with m values at x by central differences;
// f: void(const std::vector<double>& x, std::vector<double>& values), values sized m.
template <class F>
std::vector<double> central_difference_column(F&& f, std::vector<double> x, std::size_t i,
                                              std::size_t m, double h = 1e-6) {
  std::vector<double> vp(m), vm(m);
  const double xi = x[i];
  x[i] = xi + h;
  f(x, vp);
  x[i] = xi - h;
  f(x, vm);
  for (std::size_t c = 0; c < m; ++c) vp[c] = (vp[c] - vm[c]) / (2 * h);
  return vp;
}

}  // namespace sai::test
