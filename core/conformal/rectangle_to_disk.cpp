#include "core/conformal/rectangle_to_disk.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <string>

#include "core/common/errors.h"

namespace otquad {

namespace {

using Complex = std::complex<double>;

// Terms n = -kTerms..kTerms of the bilateral theta series. For q <= exp(-2 pi) the largest one left
// out is below exp(-30 pi) of the largest kept, anywhere in the rectangle.
constexpr int kTerms = 4;

}  // namespace

RectangleToDisk::RectangleToDisk(double width, double height) {
  if (!(width > 0) || !(height > 0) || !std::isfinite(width) || !std::isfinite(height))
    throw InputError("invalid-rectangle",
                     "rectangle to disk: sides must be positive and finite (width " + std::to_string(width) +
                         ", height " + std::to_string(height) + ")");
  turned_ = width > height;
  width_ = turned_ ? height : width;
  const double tall = turned_ ? width : height;
  log_q_ = -2.0 * std::numbers::pi * tall / width_;
}

Eigen::Vector2d RectangleToDisk::operator()(const Eigen::Vector2d& p) const {
  const Eigen::Vector2d t = turned_ ? Eigen::Vector2d(width_ - p.y(), p.x()) : p;
  const double x = std::numbers::pi * (t.x() / width_ - 0.5), y = std::numbers::pi * t.y() / width_;
  // theta4(v) = sum (-1)^n q^(n^2) e^(2inv), theta1(v) = -i sum (-1)^n q^((n+1/2)^2) e^(i(2n+1)v).
  // Their terms grow like e^(|Im|) towards the top side; both are scaled by the same e^(-s) (the
  // ratio does not change), s the largest real exponent, so nothing overflows for any aspect.
  const double s = std::max(0.0, 0.25 * log_q_ + y);
  Complex theta1 = 0, theta4 = 0;
  for (int n = -kTerms; n <= kTerms; ++n) {
    const double sign = n % 2 == 0 ? 1.0 : -1.0;
    const double m = n + 0.5;
    theta4 += sign * std::exp(Complex(log_q_ * n * n - 2.0 * n * y - s, 2.0 * n * x));
    theta1 += sign * std::exp(Complex(log_q_ * m * m - 2.0 * m * y - s, 2.0 * m * x));
  }
  theta1 *= Complex(0, -1);
  const Complex i_theta4 = Complex(0, 1) * theta4;
  const Complex w = (theta1 - i_theta4) / (theta1 + i_theta4);
  return {w.real(), w.imag()};
}

}  // namespace otquad
