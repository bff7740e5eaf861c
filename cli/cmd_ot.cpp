#include "cli/args.h"
#include "cli/commands.h"

namespace otquad::cli {

int ot_command(const Args&) { throw UsageError{"this command is not built yet"}; }

}  // namespace otquad::cli
