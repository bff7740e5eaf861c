// SVG by plain string building: the pictures are simple (polygons, one path, a legend) and an
// SVG library would add a dependency for no gain. Coordinates are rounded to 0.1 px and
// colours quantised to kLevels classes defined once in a <style>, which keeps a 50k-triangle
// picture near 3 MB.
#include "render/svg.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string_view>

#include "core/common/errors.h"

namespace otquad {

namespace {

constexpr int kLevels = 128;  // colour classes c0 .. c127

// Viridis (van der Walt & Smith 2015, perceptually uniform, colour-blind safe) at 9 stops.
constexpr std::array<std::array<int, 3>, 9> kViridis{{{0x44, 0x01, 0x54}, {0x47, 0x2c, 0x7a},
                                                      {0x3b, 0x51, 0x8b}, {0x2c, 0x71, 0x8e},
                                                      {0x21, 0x90, 0x8d}, {0x27, 0xad, 0x81},
                                                      {0x5c, 0xc8, 0x63}, {0xaa, 0xdc, 0x32},
                                                      {0xfd, 0xe7, 0x25}}};

std::string hex_colour(double t) {
  t = std::clamp(t, 0.0, 1.0) * (kViridis.size() - 1);
  const int k = std::min(static_cast<int>(t), static_cast<int>(kViridis.size()) - 2);
  const double f = t - k;
  char buf[8];
  int rgb[3];
  for (int c = 0; c < 3; ++c) rgb[c] = static_cast<int>(std::lround(kViridis[k][c] * (1 - f) + kViridis[k + 1][c] * f));
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", rgb[0], rgb[1], rgb[2]);
  return buf;
}

class Svg {
 public:
  Svg& operator<<(std::string_view s) {
    text_.append(s);
    return *this;
  }
  Svg& operator<<(char c) {
    text_.push_back(c);
    return *this;
  }
  Svg& operator<<(int v) {
    char buf[16];
    text_.append(buf, std::to_chars(buf, buf + sizeof buf, v).ptr);
    return *this;
  }
  // Fixed-point, trailing zeros dropped: "12.3", "12", "-0.5".
  Svg& num(double v, int digits = 1) {
    if (!std::isfinite(v)) v = 0;
    char buf[48];
    char* end = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, digits).ptr;
    if (std::find(buf, end, '.') != end) {
      while (end[-1] == '0') --end;
      if (end[-1] == '.') --end;
    }
    if (end - buf == 2 && buf[0] == '-' && buf[1] == '0') return *this << '0';
    text_.append(buf, end);
    return *this;
  }
  std::string take() { return std::move(text_); }

 private:
  std::string text_;
};

// A short label for a value: "0.0123", "1.5e+04".
std::string label(double v) {
  char buf[32];
  const double a = std::abs(v);
  std::snprintf(buf, sizeof buf, (a != 0 && (a < 1e-3 || a >= 1e4)) ? "%.3g" : "%.4g", v);
  return buf;
}

// Maps rho to [0, 1]: log scale for a wide range, linear otherwise.
struct ColourScale {
  double lo = 0, hi = 1;
  bool log = false;
  ColourScale(const std::vector<double>& rho) {
    lo = std::numeric_limits<double>::infinity();
    hi = -lo;
    for (double r : rho)
      if (std::isfinite(r)) lo = std::min(lo, r), hi = std::max(hi, r);
    if (!(lo <= hi)) lo = hi = 0;
    log = lo > 0 && hi / lo > 10;
  }
  double operator()(double r) const {
    if (!(hi > lo)) return 0.5;
    return log ? (std::log(r) - std::log(lo)) / (std::log(hi) - std::log(lo)) : (r - lo) / (hi - lo);
  }
  int level(double r) const {
    if (!std::isfinite(r)) return -1;
    return std::clamp(static_cast<int>((*this)(r) * kLevels), 0, kLevels - 1);
  }
};

void check_render_input(const QuadMesh& quads, const std::vector<Eigen::Vector2d>& uv,
                        const std::vector<std::array<int, 3>>& faces, const std::vector<double>& rho) {
  if (rho.size() != uv.size())
    throw InputError("bad-render-input", "domain_svg: " + std::to_string(rho.size()) +
                                             " density values for " + std::to_string(uv.size()) + " vertices");
  for (size_t f = 0; f < faces.size(); ++f)
    for (int v : faces[f])
      if (v < 0 || v >= static_cast<int>(uv.size()))
        throw InputError("bad-render-input", "domain_svg: face " + std::to_string(f) + " refers to vertex " +
                                                 std::to_string(v) + " of " + std::to_string(uv.size()));
  for (const auto& q : quads.quads)
    for (int v : q)
      if (!quads.params.empty() && (v < 0 || v >= static_cast<int>(quads.params.size())))
        throw InputError("bad-render-input", "domain_svg: a quad refers to node " + std::to_string(v) +
                                                 " of " + std::to_string(quads.params.size()));
}

// Polyline through `pts`, dropping points collinear with their neighbours (an exact regular
// grid line then costs two points, a pulled-through curved one keeps its shape).
template <class ToPx>
void polyline(Svg& svg, const std::vector<Eigen::Vector2d>& pts, const ToPx& to_px) {
  std::vector<Eigen::Vector2d> px;
  px.reserve(pts.size());
  for (const auto& p : pts) px.push_back(to_px(p));
  for (size_t k = 0; k < px.size(); ++k) {
    if (k > 0 && k + 1 < px.size()) {
      const Eigen::Vector2d a = px[k] - px[k - 1], b = px[k + 1] - px[k];
      if (std::abs(a.x() * b.y() - a.y() * b.x()) <= 1e-3 * (a.norm() * b.norm()) && a.dot(b) > 0) continue;
    }
    svg << (k == 0 ? 'M' : 'L');
    svg.num(px[k].x()) << ' ';
    svg.num(px[k].y());
  }
}

}  // namespace

std::string domain_svg(const Box2& domain, const QuadMesh& quads, const std::vector<Eigen::Vector2d>& uv,
                       const std::vector<std::array<int, 3>>& faces, const std::vector<double>& rho_per_vertex) {
  check_render_input(quads, uv, faces, rho_per_vertex);
  const double w = domain.width() > 0 ? domain.width() : 1, h = domain.height() > 0 ? domain.height() : 1;
  const double scale = std::min(800 / w, 600 / h);
  const double plot_w = w * scale, plot_h = h * scale, margin = 20;
  const double legend_h = std::max(120.0, plot_h), legend_x = margin + plot_w + 30;
  const double total_w = legend_x + 110, total_h = std::max(plot_h, legend_h) + 2 * margin;
  auto to_px = [&](const Eigen::Vector2d& p) {
    return Eigen::Vector2d(margin + (p.x() - domain.lo.x()) * scale, margin + (domain.hi.y() - p.y()) * scale);
  };
  const ColourScale colour(rho_per_vertex);

  Svg svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"";
  svg.num(total_w) << "\" height=\"";
  svg.num(total_h) << "\" viewBox=\"0 0 ";
  svg.num(total_w) << ' ';
  svg.num(total_h) << "\" font-family=\"sans-serif\" font-size=\"12\">\n<style>\n";
  for (int k = 0; k < kLevels; ++k) {
    const std::string c = hex_colour((k + 0.5) / kLevels);
    svg << ".c" << k << "{fill:" << c << ";stroke:" << c << "}";
    svg << ((k % 4 == 3) ? "\n" : "");
  }
  svg << ".nan{fill:#bbbbbb;stroke:#bbbbbb}\n</style>\n";
  svg << "<title>parameter domain: density and quad grid</title>\n";
  svg << "<rect x=\"";
  svg.num(margin) << "\" y=\"";
  svg.num(margin) << "\" width=\"";
  svg.num(plot_w) << "\" height=\"";
  svg.num(plot_h) << "\" fill=\"#f4f4f4\" stroke=\"#444\" stroke-width=\"1\"/>\n";

  const bool raster = static_cast<int>(faces.size()) > kSvgMaxTrianglePolygons;
  if (!raster) {
    // Same-colour stroke hides the hairline seams anti-aliasing leaves between polygons.
    svg << "<g id=\"density\" stroke-width=\"0.8\" stroke-linejoin=\"round\">\n";
    for (const auto& f : faces) {
      const double r = (rho_per_vertex[f[0]] + rho_per_vertex[f[1]] + rho_per_vertex[f[2]]) / 3;
      const int level = colour.level(r);
      svg << "<polygon points=\"";
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector2d p = to_px(uv[f[k]]);
        if (k) svg << ' ';
        svg.num(p.x()) << ',';
        svg.num(p.y());
      }
      if (level < 0)
        svg << "\" class=\"nan\"/>\n";
      else
        svg << "\" class=\"c" << level << "\"/>\n";
    }
    svg << "</g>\n";
  } else {
    // Raster of ~4 px cells, each coloured by rho interpolated linearly at its centre in the
    // triangle that contains it (found by rasterising the triangles, as in the quad pull-back).
    const int cols = std::max(1, static_cast<int>(std::lround(plot_w / 4))),
              rows = std::max(1, static_cast<int>(std::lround(plot_h / 4)));
    const double cw = w / cols, ch = h / rows;
    std::vector<double> sample(static_cast<size_t>(cols) * rows, std::numeric_limits<double>::quiet_NaN());
    std::vector<double> depth(sample.size(), -std::numeric_limits<double>::infinity());
    for (const auto& f : faces) {
      const Eigen::Vector2d a = uv[f[0]], b = uv[f[1]], c = uv[f[2]];
      const double area = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
      if (area == 0 || !std::isfinite(area)) continue;
      const Eigen::Vector2d lo = a.cwiseMin(b).cwiseMin(c), hi = a.cwiseMax(b).cwiseMax(c);
      const int i0 = static_cast<int>(std::clamp(std::ceil((lo.x() - domain.lo.x()) / cw - 0.5), 0.0, double(cols)));
      const int i1 = static_cast<int>(std::clamp(std::floor((hi.x() - domain.lo.x()) / cw - 0.5), -1.0, cols - 1.0));
      const int j0 = static_cast<int>(std::clamp(std::ceil((lo.y() - domain.lo.y()) / ch - 0.5), 0.0, double(rows)));
      const int j1 = static_cast<int>(std::clamp(std::floor((hi.y() - domain.lo.y()) / ch - 0.5), -1.0, rows - 1.0));
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
          const Eigen::Vector2d p(domain.lo.x() + (i + 0.5) * cw, domain.lo.y() + (j + 0.5) * ch);
          const Eigen::Vector2d ap = p - a, ab = b - a, ac = c - a;
          const double l1 = (ap.x() * ac.y() - ap.y() * ac.x()) / area;
          const double l2 = (ab.x() * ap.y() - ab.y() * ap.x()) / area;
          const double l0 = 1 - l1 - l2, m = std::min({l0, l1, l2});
          const size_t cell = static_cast<size_t>(j) * cols + i;
          if (m < -1e-12 || m <= depth[cell]) continue;
          depth[cell] = m;
          sample[cell] = l0 * rho_per_vertex[f[0]] + l1 * rho_per_vertex[f[1]] + l2 * rho_per_vertex[f[2]];
        }
    }
    // Runs of equal colour along each row become one rect; the group maps cell units to px.
    svg << "<g id=\"density\" shape-rendering=\"crispEdges\" stroke=\"none\" transform=\"translate(";
    svg.num(margin) << ' ';
    svg.num(margin) << ") scale(";
    svg.num(plot_w / cols, 4) << ' ';
    svg.num(plot_h / rows, 4) << ")\">\n";
    for (int j = 0; j < rows; ++j) {
      const int y = rows - 1 - j;  // SVG rows run downwards
      for (int i = 0; i < cols;) {
        const int level = std::isnan(sample[static_cast<size_t>(j) * cols + i])
                              ? -2
                              : colour.level(sample[static_cast<size_t>(j) * cols + i]);
        int run = 1;
        while (i + run < cols) {
          const double s = sample[static_cast<size_t>(j) * cols + i + run];
          if ((std::isnan(s) ? -2 : colour.level(s)) != level) break;
          ++run;
        }
        if (level != -2) {
          svg << "<rect x=\"" << i << "\" y=\"" << y << "\" width=\"" << run << "\" height=\"1\" class=\"";
          if (level < 0)
            svg << "nan";
          else
            svg << 'c' << level;
          svg << "\"/>\n";
        }
        i += run;
      }
    }
    svg << "</g>\n";
  }

  // The quad grid, from the nodes' parameter positions.
  if (!quads.params.empty() && !quads.quads.empty()) {
    const double cell_px = std::sqrt(plot_w * plot_h / quads.quads.size());
    svg << "<path class=\"quad-grid\" fill=\"none\" stroke=\"#000\" stroke-opacity=\"0.55\" stroke-width=\"";
    svg.num(std::clamp(0.12 * cell_px, 0.1, 1.0), 2) << "\" d=\"";
    const int nx = quads.nx, ny = quads.ny;
    const bool structured = nx > 0 && ny > 0 && quads.quads.size() == static_cast<size_t>(nx) * ny &&
                            quads.params.size() == static_cast<size_t>(nx + 1) * (ny + 1);
    if (structured) {
      std::vector<Eigen::Vector2d> line;
      for (int j = 0; j <= ny; ++j) {
        line.clear();
        for (int i = 0; i <= nx; ++i) line.push_back(quads.params[static_cast<size_t>(j) * (nx + 1) + i]);
        polyline(svg, line, to_px);
      }
      for (int i = 0; i <= nx; ++i) {
        line.clear();
        for (int j = 0; j <= ny; ++j) line.push_back(quads.params[static_cast<size_t>(j) * (nx + 1) + i]);
        polyline(svg, line, to_px);
      }
    } else {
      for (const auto& q : quads.quads) {
        for (int k = 0; k < 4; ++k) {
          const Eigen::Vector2d p = to_px(quads.params[q[k]]);
          svg << (k == 0 ? 'M' : 'L');
          svg.num(p.x()) << ' ';
          svg.num(p.y());
        }
        svg << 'Z';
      }
    }
    svg << "\"/>\n";
  }

  // Legend: a vertical colour bar, max at the top.
  svg << "<defs><linearGradient id=\"rho-scale\" x1=\"0\" y1=\"1\" x2=\"0\" y2=\"0\">";
  for (int k = 0; k <= 8; ++k) {
    svg << "<stop offset=\"";
    svg.num(k / 8.0, 3) << "\" stop-color=\"" << hex_colour(k / 8.0) << "\"/>";
  }
  svg << "</linearGradient></defs>\n";
  svg << "<g id=\"legend\">\n<rect x=\"";
  svg.num(legend_x) << "\" y=\"";
  svg.num(margin) << "\" width=\"18\" height=\"";
  svg.num(legend_h) << "\" fill=\"url(#rho-scale)\" stroke=\"#444\"/>\n";
  auto text = [&](double x, double y, const std::string& s) {
    svg << "<text x=\"";
    svg.num(x) << "\" y=\"";
    svg.num(y) << "\">" << s << "</text>\n";
  };
  text(legend_x + 24, margin + 10, "max " + label(colour.hi));
  text(legend_x + 24, margin + legend_h, "min " + label(colour.lo));
  text(legend_x + 24, margin + legend_h / 2 + 4, colour.log ? "rho (log)" : "rho");
  svg << "</g>\n</svg>\n";
  return svg.take();
}

std::string convergence_svg(const std::vector<OtIteration>& trace) {
  const double width = 640, height = 430, left = 70, right = 60, top = 40, bottom = 80;
  const double pw = width - left - right, ph = height - top - bottom;
  Svg svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"640\" height=\"430\" viewBox=\"0 0 640 430\" "
         "font-family=\"sans-serif\" font-size=\"12\">\n<title>OT convergence</title>\n";
  svg << "<rect width=\"640\" height=\"430\" fill=\"#ffffff\"/>\n";
  if (trace.empty()) {
    svg << "<text x=\"320\" y=\"200\" text-anchor=\"middle\">no Newton iterations</text>\n</svg>\n";
    return svg.take();
  }

  // Axis ranges: whole decades for the errors, the trace's iterations.
  double emin = std::numeric_limits<double>::infinity(), emax = 0;
  int it_lo = trace.front().iteration, it_hi = trace.front().iteration;
  for (const auto& t : trace) {
    for (double e : {t.max_rel_error, t.l1_rel_error})
      if (e > 0 && std::isfinite(e)) emin = std::min(emin, e), emax = std::max(emax, e);
    it_lo = std::min(it_lo, t.iteration);
    it_hi = std::max(it_hi, t.iteration);
  }
  if (it_hi == it_lo) --it_lo;
  if (!(emax > 0)) emin = 1e-16, emax = 1;
  int dlo = static_cast<int>(std::floor(std::log10(emin))), dhi = static_cast<int>(std::ceil(std::log10(emax)));
  if (dhi <= dlo) dhi = dlo + 1;
  auto x_of = [&](double it) { return left + (it - it_lo) / double(std::max(1, it_hi - it_lo)) * pw; };
  auto y_of_error = [&](double e) {
    const double d = e > 0 && std::isfinite(e) ? std::log10(e) : dlo;
    return top + (dhi - std::clamp(d, double(dlo), double(dhi))) / (dhi - dlo) * ph;
  };
  auto y_of_step = [&](double s) { return top + (1 - std::clamp(s, 0.0, 1.0)) * ph; };
  auto text = [&](double x, double y, std::string_view anchor, const std::string& s, std::string_view extra = {}) {
    svg << "<text x=\"";
    svg.num(x) << "\" y=\"";
    svg.num(y) << "\" text-anchor=\"" << anchor << '"' << extra << '>' << s << "</text>\n";
  };

  // Decade grid lines with labels (every other one when there are many).
  svg << "<g id=\"grid\" stroke=\"#dddddd\" stroke-width=\"1\">\n";
  const int label_every = (dhi - dlo) > 10 ? 2 : 1;
  for (int d = dlo; d <= dhi; ++d) {
    svg << "<line x1=\"";
    svg.num(left) << "\" x2=\"";
    svg.num(left + pw) << "\" y1=\"";
    svg.num(y_of_error(std::pow(10.0, d))) << "\" y2=\"";
    svg.num(y_of_error(std::pow(10.0, d))) << "\"/>\n";
  }
  svg << "</g>\n";
  for (int d = dlo; d <= dhi; ++d)
    if ((d - dlo) % label_every == 0) text(left - 6, y_of_error(std::pow(10.0, d)) + 4, "end", "1e" + std::to_string(d));
  const int it_step = std::max(1, (it_hi - it_lo + 9) / 10);
  for (int it = it_lo; it <= it_hi; it += it_step) text(x_of(it), top + ph + 16, "middle", std::to_string(it));
  for (int k = 0; k <= 4; ++k) text(left + pw + 6, y_of_step(k / 4.0) + 4, "start", label(k / 4.0));

  svg << "<path class=\"axes\" fill=\"none\" stroke=\"#222\" stroke-width=\"1\" d=\"M";
  svg.num(left) << ' ';
  svg.num(top) << 'V';
  svg.num(top + ph) << 'H';
  svg.num(left + pw) << 'V';
  svg.num(top) << "\"/>\n";
  text(left + pw / 2, top + ph + 34, "middle", "Newton iteration");
  text(18, top + ph / 2, "middle", "relative error", " transform=\"rotate(-90 18 " + std::to_string(int(top + ph / 2)) + ")\"");
  text(width - 12, top + ph / 2, "middle", "step length &#945;",
       " transform=\"rotate(90 " + std::to_string(int(width - 12)) + ' ' + std::to_string(int(top + ph / 2)) + ")\"");

  auto series = [&](std::string_view cls, std::string_view style, auto&& y_of) {
    svg << "<path class=\"series " << cls << "\" fill=\"none\" " << style << " d=\"";
    for (size_t k = 0; k < trace.size(); ++k) {
      svg << (k == 0 ? 'M' : 'L');
      svg.num(x_of(trace[k].iteration)) << ' ';
      svg.num(y_of(trace[k]));
    }
    svg << "\"/>\n";
  };
  series("max-rel", "stroke=\"#d62728\" stroke-width=\"2\"", [&](const OtIteration& t) { return y_of_error(t.max_rel_error); });
  series("l1", "stroke=\"#1f77b4\" stroke-width=\"2\"", [&](const OtIteration& t) { return y_of_error(t.l1_rel_error); });
  series("step", "stroke=\"#2ca02c\" stroke-width=\"1\" stroke-dasharray=\"4 3\"",
         [&](const OtIteration& t) { return y_of_step(t.step); });
  // Step markers: hollow when the line search had to halve.
  svg << "<g id=\"steps\" stroke=\"#2ca02c\" stroke-width=\"1.5\">\n";
  for (const auto& t : trace) {
    svg << "<circle cx=\"";
    svg.num(x_of(t.iteration)) << "\" cy=\"";
    svg.num(y_of_step(t.step)) << "\" r=\"3\" fill=\"" << (t.halvings > 0 ? "#ffffff" : "#2ca02c") << "\"><title>iteration "
        << t.iteration << ": step " << label(t.step) << ", " << t.halvings << " halvings</title></circle>\n";
  }
  svg << "</g>\n";

  // Legend: one row below the plot, where no data can hide it.
  const double ly = height - 16;
  svg << "<g id=\"legend\">\n";
  const char* names[3] = {"max relative error", "L1 relative error", "step length (hollow: halved)"};
  const char* colours[3] = {"#d62728", "#1f77b4", "#2ca02c"};
  const double lx[3] = {left, left + 150, left + 290};
  for (int k = 0; k < 3; ++k) {
    svg << "<line x1=\"";
    svg.num(lx[k]) << "\" x2=\"";
    svg.num(lx[k] + 20) << "\" y1=\"";
    svg.num(ly - 4) << "\" y2=\"";
    svg.num(ly - 4) << "\" stroke=\"" << colours[k] << "\" stroke-width=\"2\"/>\n";
    text(lx[k] + 26, ly, "start", names[k], " font-size=\"11\"");
  }
  svg << "</g>\n";
  text(left + pw / 2, 22, "middle", "Optimal transport: Newton convergence", " font-size=\"14\"");
  svg << "</svg>\n";
  return svg.take();
}

}  // namespace otquad
