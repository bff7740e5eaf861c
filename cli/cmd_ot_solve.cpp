// otquad ot-solve PROBLEM.txt [--trace T.json] [--tolerance X] [--max-iterations N]
#include <charconv>
#include <cstdio>
#include <fstream>

#include <nlohmann/json.hpp>

#include "cli/args.h"
#include "cli/commands.h"
#include "codec/report_json.h"
#include "core/common/errors.h"
#include "core/common/timer.h"
#include "core/ot/ot_problem_io.h"
#include "core/ot/semi_discrete_ot.h"

namespace otquad::cli {
namespace {

template <class T>
T parse_number(const std::string& option, const std::string& text) {
  T value{};
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size())
    throw UsageError{"option " + option + " expects a number, got '" + text + "'"};
  return value;
}

}  // namespace

int ot_solve_command(const Args& args) {
  const ParsedArgs parsed(args, {"--trace", "--tolerance", "--max-iterations"}, {});
  const std::string& path = parsed.only_positional("problem file");
  OtOptions options;
  if (auto v = parsed.value("--tolerance")) {
    options.tolerance = parse_number<double>("--tolerance", *v);
    if (!(options.tolerance > 0)) throw UsageError{"--tolerance must be > 0"};
  }
  if (auto v = parsed.value("--max-iterations")) {
    options.max_iterations = parse_number<int>("--max-iterations", *v);
    if (options.max_iterations < 1) throw UsageError{"--max-iterations must be >= 1"};
  }

  Timer read_timer;
  const OtProblem problem = read_ot_problem(path);
  const double read_seconds = read_timer.seconds();
  const OtResult result = solve_semi_discrete_ot(problem, options);

  if (auto trace_path = parsed.value("--trace")) {
    std::ofstream out(*trace_path);
    out << codec::to_json(result, problem, options).dump(2) << '\n';
    if (!out) throw InputError("io-error", "cannot write the trace '" + *trace_path + "'");
  }
  const double final_error = result.trace.empty() ? result.initial_max_rel_error : result.trace.back().max_rel_error;
  std::printf("%s: %zu points, read in %.3f s\n", path.c_str(), problem.points.size(), read_seconds);
  std::printf("%s after %zu Newton iterations, %d evaluations, %d analyses: max relative error %.3g "
              "(start %.3g, tolerance %.3g)\n",
              result.converged ? "converged" : "NOT converged", result.trace.size(), result.evaluations,
              result.analyses, final_error, result.initial_max_rel_error, options.tolerance);
  std::printf("%.3f s (triangulation %.3f, integration %.3f, factorisation %.3f)\n", result.seconds,
              result.triangulation_seconds, result.integration_seconds, result.factorization_seconds);
  if (!result.converged) {
    if (result.stalled)
      std::fprintf(stderr, "otquad ot-solve: ot stage failed: the error stalled at %.3g (floating-point floor) "
                   "above the tolerance %.3g\n", final_error, options.tolerance);
    else
      std::fprintf(stderr, "otquad ot-solve: ot stage failed: no convergence within %d iterations\n",
                   options.max_iterations);
    return 2;
  }
  return 0;
}

}  // namespace otquad::cli
