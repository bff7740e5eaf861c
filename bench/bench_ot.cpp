// Semi-discrete OT benchmark: time to solution at several tolerances, Newton iterations,
// evaluations, the time split per evaluation, and peak RSS; for random points with a smooth
// density (uniform masses, and a Gaussian mass bump) and for problem files given on the command
// line. Each case runs in a forked child so its peak RSS is its own.
//
//   bench_ot [--sizes 5000,20000,...] [--tolerances 1e-3,1e-6] [--bump-ratio R]
//            [--series uniform|bump|both] [--single-level|--multilevel] [--no-frozen-factor]
//            [PROBLEM.txt...]
//   bench_ot --write N RATIO OUT.txt     (write a random problem file and exit)
// Without problem files it runs the pipeline's problems in ../problems next to the source tree
// (e.g. /work/problems for /work/wt-ot) when that folder exists. The machine may be shared:
// each row gives the process CPU time and the 1-minute load average next to the wall time.
// With OTQUAD_BENCH_TRACE set, each case also prints its Newton trace and triangulation rebuilds
// to stderr.
// Like the otquad executables, the bench first makes app::configure_process_memory's settings
// (it re-executes itself with glibc's huge-page heap tunable: on this VM a 4 KiB page fault costs
// several microseconds, and Alex + face103k at 1e-3 took 37k of them without it, 3.9k-4.6k with
// it); OTQUAD_NO_HUGEPAGES=1 measures without.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <algorithm>
#include <cstdlib>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "bench/bench_support.h"

#include "core/common/timer.h"
#include "core/ot/ot_problem_io.h"
#include "core/ot/semi_discrete_ot.h"

namespace {

using namespace otquad;

// Points with density proportional to 0.2 + sin^2(3s) cos^2(2t) on a 1.6 x 1 rectangle, the
// domain slightly larger (as the pipeline scales the conformal rectangle by 1.1). Masses are
// uniform (ratio 1) or 1 + (ratio-1) exp(-|y-c|^2/r^2), a "nose bump".
OtProblem random_problem(int n, double ratio, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Box2 rect{{0.0, 0.0}, {1.6, 1.0}};
  OtProblem problem;
  problem.domain = rect.scaled(1.1);
  while (static_cast<int>(problem.points.size()) < n) {
    const double s = u(rng), t = u(rng);
    const double density = (0.2 + std::pow(std::sin(3.0 * s) * std::cos(2.0 * t), 2)) / 1.2;
    if (u(rng) > density) continue;
    problem.points.emplace_back(rect.lo.x() + s * rect.width(), rect.lo.y() + t * rect.height());
  }
  const Eigen::Vector2d c(0.55 * rect.width(), 0.5 * rect.height());
  const double r = 0.12;
  for (const auto& p : problem.points)
    problem.masses.push_back(ratio == 1.0 ? 1.0 : 1.0 + (ratio - 1.0) * std::exp(-(p - c).squaredNorm() / (r * r)));
  return problem;
}

std::vector<double> parse_list(const std::string& text) {
  std::vector<double> values;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) values.push_back(std::stod(item));
  return values;
}

struct Variant {
  bool multilevel = OtOptions{}.multilevel;
  bool frozen_factor = OtOptions{}.frozen_factor;
};

void run_case(const std::string& name, const std::function<OtProblem()>& make, double tolerance, Variant variant) {
  std::fflush(stdout);
  const pid_t child = fork();
  if (child < 0) {
    std::perror("fork");
    std::exit(2);
  }
  if (child == 0) {
    const OtProblem problem = make();
    OtOptions options;
    options.tolerance = tolerance;
    options.max_iterations = 200;
    options.multilevel = variant.multilevel;
    options.frozen_factor = variant.frozen_factor;
    std::string status = "ok";
    OtResult r;
    try {
      r = solve_semi_discrete_ot(problem, options);
      if (!r.converged) status = r.stalled ? "stalled" : "no convergence";
    } catch (const std::exception& e) {
      status = e.what();
    }
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    const double masses_ratio = [&] {
      double lo = HUGE_VAL, hi = 0;
      for (double m : problem.masses) lo = std::min(lo, m), hi = std::max(hi, m);
      return hi / lo;
    }();
    const double cpu = usage.ru_utime.tv_sec + usage.ru_stime.tv_sec + 1e-6 * (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
    double load[1] = {0};
    if (getloadavg(load, 1) != 1) load[0] = -1;
    // Newton iterations of the finest level; "levels" the points per level, coarsest first.
    std::string levels;
    int coarse_iterations = 0;
    for (std::size_t l = 0; l < r.levels.size(); ++l) {
      if (l > 0) levels += '/';
      levels += std::to_string(r.levels[l].points);
      if (l + 1 < r.levels.size()) coarse_iterations += r.levels[l].iterations;
    }
    const double factor_only = r.factorization_seconds - r.analysis_seconds - r.solve_seconds;
    std::printf("| %s | %zu | %.1e | %.0e | %s | %s | %zu (+%d) | %d | %d | %d | %d (%d its) | %.3f | %.3f | %.1f | %.3f | %.3f | %.3f | %.3f | %.3f | %.0f |\n",
                name.c_str(), problem.points.size(), masses_ratio, tolerance, status.c_str(), levels.c_str(),
                r.trace.size(), coarse_iterations, r.evaluations, r.analyses, r.factorizations, r.pcg_solves,
                r.pcg_iterations, r.seconds, cpu, load[0], r.triangulation_seconds, r.integration_seconds,
                r.analysis_seconds, factor_only, r.solve_seconds, usage.ru_maxrss / 1024.0);
    if (std::getenv("OTQUAD_BENCH_TRACE")) {
      std::fprintf(stderr, "%s tol %.0e: rebuilds %d of %d evaluations\n", name.c_str(), tolerance,
                   r.triangulation_rebuilds, r.evaluations);
      for (const OtIteration& it : r.trace)
        std::fprintf(stderr, "  it %2d  err %.3e  l1 %.3e  step %.4f  halvings %d  empty %d  min/target %.3f  t %.3f\n",
                     it.iteration, it.max_rel_error, it.l1_rel_error, it.step, it.halvings, it.empty_cells,
                     it.min_cell_over_target, it.seconds);
    }
    std::fflush(stdout);
    std::_Exit(0);
  }
  int wstatus = 0;
  waitpid(child, &wstatus, 0);
  if (!WIFEXITED(wstatus) || WEXITSTATUS(wstatus) != 0)
    std::printf("| %s | | | %.0e | crashed | | | | | | | | | | | | | | | |\n", name.c_str(), tolerance);
}

}  // namespace

int main(int argc, char** argv) {
  otquad::app::configure_process_memory(argv);
  std::vector<double> sizes = {5000, 20000, 50000, 134000, 500000};
  std::vector<double> tolerances = {1e-3, 1e-6};
  double bump_ratio = 1e4;
  std::vector<std::string> files;
  Variant variant;
  std::string series = "both";  // of random problems: uniform, bump or both
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    if (a == "--sizes" && k + 1 < argc) {
      sizes = parse_list(argv[++k]);
    } else if (a == "--tolerances" && k + 1 < argc) {
      tolerances = parse_list(argv[++k]);
    } else if (a == "--bump-ratio" && k + 1 < argc) {
      bump_ratio = std::stod(argv[++k]);
    } else if (a == "--series" && k + 1 < argc) {
      series = argv[++k];
    } else if (a == "--single-level") {
      variant.multilevel = false;
    } else if (a == "--multilevel") {
      variant.multilevel = true;
    } else if (a == "--no-frozen-factor") {
      variant.frozen_factor = false;
    } else if (a == "--write" && k + 3 < argc) {
      write_ot_problem(random_problem(std::atoi(argv[k + 1]), std::stod(argv[k + 2]), 1), argv[k + 3]);
      return 0;
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "usage: bench_ot [--sizes N,N,..] [--tolerances T,T] [--bump-ratio R] [--series uniform|bump|both] [--single-level|--multilevel] [--no-frozen-factor] [PROBLEM.txt...]\n");
      return 1;
    } else {
      files.push_back(a);
    }
  }
  if (files.empty()) {
    const std::filesystem::path dir = std::filesystem::path(OTQUAD_SOURCE_DIR) / ".." / "problems";
    std::error_code ec;
    if (std::filesystem::is_directory(dir, ec))
      for (const auto& entry : std::filesystem::directory_iterator(dir, ec))
        if (entry.path().extension() == ".txt") files.push_back(entry.path().lexically_normal().string());
    std::sort(files.begin(), files.end());
  }
  std::printf("| case | n | mass ratio | tolerance | status | levels | Newton its (+coarse) | evaluations | analyses | "
              "factorisations | PCG solves | wall s | process CPU s | load avg | triangulation s | integration s | "
              "analysis s | factorisation s | solves+PCG s | peak RSS MB |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const std::string& file : files)
    for (double tol : tolerances) run_case(file, [&] { return read_ot_problem(file); }, tol, variant);
  std::vector<double> ratios = {1.0, bump_ratio};
  if (series == "uniform") ratios = {1.0};
  if (series == "bump") ratios = {bump_ratio};
  for (double ratio : ratios)
    for (double n : sizes)
      for (double tol : tolerances)
        run_case(ratio == 1.0 ? "random, uniform masses" : "random, mass bump",
                 [&] { return random_problem(static_cast<int>(n), ratio, 1); }, tol, variant);
  return 0;
}
