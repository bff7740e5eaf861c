#include <doctest/doctest.h>

#include <cmath>
#include <complex>
#include <limits>
#include <numbers>

#include <boost/math/special_functions/ellint_1.hpp>
#include <boost/math/special_functions/jacobi_elliptic.hpp>

#include "core/common/errors.h"
#include "core/conformal/rectangle_to_disk.h"

using namespace otquad;

namespace {

using Complex = std::complex<double>;

Complex image(const RectangleToDisk& map, double x, double y) {
  const Eigen::Vector2d w = map({x, y});
  return {w.x(), w.y()};
}

// The textbook composite at u = x + iy in [-K,K]x[0,K']: sn by the addition formula from real
// arguments (Abramowitz-Stegun 16.21.1, Boost's real sn, cn, dn), then the Cayley map taking
// sn(iK'/2) = i/sqrt(k) to 0.
Complex reference(double k, double x, double y) {
  const double kp = std::sqrt(1 - k * k);
  double c, d, c1, d1;
  const double s = boost::math::jacobi_elliptic(k, x, &c, &d);
  const double s1 = boost::math::jacobi_elliptic(kp, y, &c1, &d1);
  const Complex sn = Complex(s * d1, c * d * s1 * c1) / (c1 * c1 + k * k * s * s * s1 * s1);
  const Complex a(0, 1 / std::sqrt(k));
  return (sn - a) / (sn + a);
}

}  // namespace

TEST_CASE("rectangle_to_disk: agrees with sn and the Cayley map") {
  // k <= 0.17 gives 2K <= K' (a rectangle at most as wide as tall: not turned by the map).
  for (double k : {0.001, 0.05, 0.17}) {
    CAPTURE(k);
    const double K = boost::math::ellint_1(k), Kp = boost::math::ellint_1(std::sqrt(1 - k * k));
    const double scale = 0.37;  // any similarity of the rectangle gives the same map
    const RectangleToDisk map(2 * K * scale, Kp * scale);
    double worst = 0;
    // Boost's K' is inaccurate for k' near 1, so stay off the top corners by a few percent.
    for (int i = 0; i <= 20; ++i)
      for (int j = 0; j <= 20; ++j) {
        const double x = -K + 2 * K * i / 20.0, y = 0.97 * Kp * j / 20.0;
        worst = std::max(worst, std::abs(image(map, (x + K) * scale, y * scale) - reference(k, x, y)));
      }
    CHECK(worst < 1e-10);
  }
}

TEST_CASE("rectangle_to_disk: sides onto the circle counter-clockwise, centre to 0, conformal") {
  for (const auto& [w, h] : {std::pair{1.0, 1.0}, {3.0, 1.0}, {1.0, 4.5}, {0.2, 0.21}, {12.0, 1.0}}) {
    CAPTURE(w);
    CAPTURE(h);
    const RectangleToDisk map(w, h);
    CHECK(std::abs(image(map, w / 2, h / 2)) < 1e-14);
    // Around the boundary: on the circle, the angle increasing, once around.
    const int n = 400;
    double turned = 0, worst_radius = 0;
    bool increasing = true;
    auto boundary_point = [&](int i) -> std::pair<double, double> {
      const double t = 4.0 * (i % n) / n;  // side index + fraction
      const int side = static_cast<int>(t);
      const double f = t - side;
      switch (side) {
        case 0: return {f * w, 0};
        case 1: return {w, f * h};
        case 2: return {(1 - f) * w, h};
        default: return {0, (1 - f) * h};
      }
    };
    for (int i = 0; i < n; ++i) {
      const auto [x0, y0] = boundary_point(i);
      const auto [x1, y1] = boundary_point(i + 1);
      const Complex a = image(map, x0, y0), b = image(map, x1, y1);
      worst_radius = std::max(worst_radius, std::abs(std::abs(a) - 1));
      const double d = std::arg(b / a);
      increasing = increasing && d > 0;
      turned += d;
    }
    CHECK(worst_radius < 1e-13);
    CHECK(increasing);
    CHECK(turned == doctest::Approx(2 * std::numbers::pi));
    // Cauchy-Riemann by central differences at interior points: df/dy = i df/dx. (Not on the 12:1
    // rectangle: its far ends are crowded to |f'| ~ e^-16, below what differences resolve.)
    if (std::max(w, h) > 5 * std::min(w, h)) continue;
    double worst_cr = 0;
    const double step = 1e-5 * std::min(w, h);
    for (int i = 1; i < 10; ++i)
      for (int j = 1; j < 10; ++j) {
        const double x = w * i / 10, y = h * j / 10;
        const Complex fx = (image(map, x + step, y) - image(map, x - step, y)) / (2 * step);
        const Complex fy = (image(map, x, y + step) - image(map, x, y - step)) / (2 * step);
        worst_cr = std::max(worst_cr, std::abs(fy - Complex(0, 1) * fx) / std::abs(fx));
      }
    CHECK(worst_cr < 1e-6);
  }
}

TEST_CASE("rectangle_to_disk: a square's map has its four-fold symmetry") {
  // A quarter turn of the square about its centre is a rotation of the disk about 0.
  const RectangleToDisk map(2.0, 2.0);
  const Complex turn = image(map, 2.0, 1.0) / image(map, 1.0, 0.0);
  CHECK(std::abs(std::abs(turn) - 1) < 1e-14);
  double worst = 0;
  for (double x : {0.1, 0.5, 0.93, 1.4})
    for (double y : {0.05, 0.7, 1.2, 1.9}) worst = std::max(worst, std::abs(image(map, 2 - y, x) - turn * image(map, x, y)));
  CHECK(worst < 1e-13);
}

TEST_CASE("rectangle_to_disk: bad sides") {
  CHECK_THROWS_AS(RectangleToDisk(0.0, 1.0), InputError);
  CHECK_THROWS_AS(RectangleToDisk(1.0, -1.0), InputError);
  CHECK_THROWS_AS(RectangleToDisk(1.0, std::nan("")), InputError);
  CHECK_THROWS_AS(RectangleToDisk(std::numeric_limits<double>::infinity(), 1.0), InputError);
}
