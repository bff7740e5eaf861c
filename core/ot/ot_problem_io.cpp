#include "core/ot/ot_problem_io.h"

#include <charconv>
#include <fstream>
#include <iterator>
#include <sstream>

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

  // Exactly `count` numbers on the current line.
  void numbers(double* out, int count, const char* expected) {
    const char* p = line_.data();
    const char* end = line_.data() + line_.size();
    for (int k = 0; k < count; ++k) {
      while (p < end && (*p == ' ' || *p == '\t')) ++p;
      if (p < end && *p == '+') ++p;
      const auto [next, ec] = std::from_chars(p, end, out[k]);
      if (ec != std::errc() || next == p) fail(expected);
      p = next;
    }
    while (p < end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
    if (p != end) fail(expected);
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

}  // namespace

OtProblem parse_ot_problem(std::string_view text, const std::string& name) {
  LineParser parser(text, name);
  OtProblem problem;
  if (!parser.next_line()) throw InputError("parse-error", name + ": empty OT problem (no domain line)");
  double box[4];
  parser.numbers(box, 4, "the domain 'x0 y0 x1 y1'");
  problem.domain.lo = {box[0], box[1]};
  problem.domain.hi = {box[2], box[3]};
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
  const double box[4] = {problem.domain.lo.x(), problem.domain.lo.y(), problem.domain.hi.x(), problem.domain.hi.y()};
  for (int k = 0; k < 4; ++k) {
    append_number(out, box[k]);
    out += k < 3 ? ' ' : '\n';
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
