#pragma once
// One function per `otquad` sub-command. `args` excludes the program and command names.
// Each returns the process exit code: 0 done, 1 bad input, 2 solver failure.
#include <string>
#include <vector>

namespace otquad::cli {

using Args = std::vector<std::string>;

int check_command(const Args& args);      // otquad check MESH [--json]
int conformal_command(const Args& args);  // otquad conformal MESH -o OUT.obj [--corners a,b,c,d] [--report R.json]
int run_command(const Args& args);        // otquad run MESH --spec SPEC.json -o OUT ...
int ot_command(const Args& args);         // otquad ot --dump PROBLEM.txt MESH --spec SPEC.json
int ot_solve_command(const Args& args);   // otquad ot-solve PROBLEM.txt [--trace T.json]

}  // namespace otquad::cli
