#include "core/ot/ot_problem_io.h"

#include <charconv>
#include <fstream>
#include <iterator>
#include <sstream>

#include "core/common/convex_domain.h"
#include "core/common/errors.h"

namespace otquad {
namespace {

// from_chars rather than iostreams: 500k lines parse in a few tens of milliseconds.
class LineParser {
 public:
  LineParser(std::string_view text, const std::string& name) : text_(text), name_(name) {}

  // Next non-blank line, or false at the end.
  bool next_line() {
    while (pos_ < text_.size()) {
      const std::size_t end = std::min(text_.find('\n', pos_), text_.size());
      line_ = text_.substr(pos_, end - pos_);
      pos_ = end + 1;
      ++line_number_;
      if (line_.find_first_not_of(" \t\r") != std::string_view::npos) return true;
    }
    return false;
  }

  // True when the current line starts with `word` followed by a blank; the numbers then come
  // after it.
  bool starts_with_keyword(std::string_view word) const {
    const std::size_t start = line_.find_first_not_of(" \t");
    return line_.substr(start, word.size()) == word &&
           (line_.size() == start + word.size() || line_[start + word.size()] == ' ' || line_[start + word.size()] == '\t' ||
            line_[start + word.size()] == '\r');
  }

  // "word N" with an integer N in [lo, hi].
  long keyword_count(std::string_view word, long lo, long hi, const char* expected) const {
    const std::size_t start = line_.find_first_not_of(" \t") + word.size();
    const char* p = line_.data() + start;
    const char* end = line_.data() + line_.size();
    while (p < end && (*p == ' ' || *p == '\t')) ++p;
    long value = 0;
    const auto [next, ec] = std::from_chars(p, end, value);
    if (ec != std::errc() || next == p || !rest_is_blank(next, end) || value < lo || value > hi) fail(expected);
    return value;
  }

  // Exactly `count` numbers on the current line.
  void numbers(double* out, int count, const char* expected) const {
    const char* p = line_.data();
    const char* end = line_.data() + line_.size();
    for (int k = 0; k < count; ++k) {
      while (p < end && (*p == ' ' || *p == '\t')) ++p;
      if (p < end && *p == '+') ++p;
      const auto [next, ec] = std::from_chars(p, end, out[k]);
      if (ec != std::errc() || next == p) fail(expected);
      p = next;
    }
    if (!rest_is_blank(p, end)) fail(expected);
  }

  int line_number() const { return line_number_; }
  const std::string& name() const { return name_; }

  static bool rest_is_blank(const char* p, const char* end) {
    while (p < end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
    return p == end;
  }

  [[noreturn]] void fail(const char* expected) const {
    throw InputError("parse-error", name_ + ":" + std::to_string(line_number_) + ": expected " + expected +
                                        ", got '" + std::string(line_.substr(0, 80)) + "'");
  }

 private:
  std::string_view text_;
  const std::string& name_;
  std::size_t pos_ = 0;
  std::string_view line_;
  int line_number_ = 0;
};

void append_number(std::string& out, double value) {
  char buffer[32];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, end);
}

// "polygon N" then N vertex lines; the convexity check names the offending vertex's line.
ConvexDomain parse_polygon(LineParser& parser) {
  // The bound only keeps a corrupt count from reserving gigabytes.
  const long n = parser.keyword_count("polygon", 3, 10'000'000, "'polygon N' with an integer N >= 3");
  const int first_line = parser.line_number() + 1;
  std::vector<Eigen::Vector2d> vertices;
  vertices.reserve(static_cast<std::size_t>(n));
  std::vector<int> lines;
  lines.reserve(static_cast<std::size_t>(n));
  double xy[2];
  for (long k = 0; k < n; ++k) {
    if (!parser.next_line())
      throw InputError("parse-error", parser.name() + ":" + std::to_string(parser.line_number()) + ": the polygon has " +
                                          std::to_string(k) + " of its " + std::to_string(n) +
                                          " vertices (from line " + std::to_string(first_line) + ")");
    parser.numbers(xy, 2, "a polygon vertex 'x y'");
    vertices.emplace_back(xy[0], xy[1]);
    lines.push_back(parser.line_number());
  }
  if (const auto defect = convex_polygon_defect(vertices)) {
    const int line = defect->vertex >= 0 ? lines[defect->vertex] : first_line - 1;
    throw InputError("ot-bad-domain", parser.name() + ":" + std::to_string(line) + ": " + defect->message);
  }
  return ConvexDomain::polygon(std::move(vertices));
}

}  // namespace

OtProblem parse_ot_problem(std::string_view text, const std::string& name) {
  LineParser parser(text, name);
  OtProblem problem;
  if (!parser.next_line()) throw InputError("parse-error", name + ": empty OT problem (no domain line)");
  if (parser.starts_with_keyword("polygon")) {
    problem.domain = parse_polygon(parser);
  } else {
    double box[4];
    parser.numbers(box, 4, "the domain 'x0 y0 x1 y1' or 'polygon N'");
    problem.domain = Box2{{box[0], box[1]}, {box[2], box[3]}};
  }
  problem.points.reserve(text.size() / 40);
  problem.masses.reserve(text.size() / 40);
  double row[3];
  while (parser.next_line()) {
    parser.numbers(row, 3, "'x y mass'");
    problem.points.emplace_back(row[0], row[1]);
    problem.masses.push_back(row[2]);
  }
  return problem;
}

OtProblem read_ot_problem(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("io-error", "cannot open OT problem '" + path + "'");
  std::string text;
  in.seekg(0, std::ios::end);
  const auto size = in.tellg();
  if (size > 0) {
    text.resize(static_cast<std::size_t>(size));
    in.seekg(0);
    in.read(text.data(), size);
  }
  if (!in) throw InputError("io-error", "cannot read OT problem '" + path + "'");
  return parse_ot_problem(text, path);
}

std::string format_ot_problem(const OtProblem& problem) {
  std::string out;
  out.reserve(64 * (problem.points.size() + 1));
  if (problem.domain.is_box()) {
    const Box2& b = problem.domain.bounds();
    const double box[4] = {b.lo.x(), b.lo.y(), b.hi.x(), b.hi.y()};
    for (int k = 0; k < 4; ++k) {
      append_number(out, box[k]);
      out += k < 3 ? ' ' : '\n';
    }
  } else {
    const auto& vertices = problem.domain.polygon_vertices();
    out += "polygon " + std::to_string(vertices.size()) + '\n';
    for (const Eigen::Vector2d& v : vertices) {
      append_number(out, v.x());
      out += ' ';
      append_number(out, v.y());
      out += '\n';
    }
  }
  for (std::size_t i = 0; i < problem.points.size(); ++i) {
    append_number(out, problem.points[i].x());
    out += ' ';
    append_number(out, problem.points[i].y());
    out += ' ';
    append_number(out, i < problem.masses.size() ? problem.masses[i] : 0.0);
    out += '\n';
  }
  return out;
}

void write_ot_problem(const OtProblem& problem, const std::string& path) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw InputError("io-error", "cannot write OT problem '" + path + "'");
  const std::string text = format_ot_problem(problem);
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  if (!out) throw InputError("io-error", "cannot write OT problem '" + path + "'");
}

}  // namespace otquad
