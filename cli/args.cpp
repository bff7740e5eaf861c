#include "cli/args.h"

namespace otquad::cli {

ParsedArgs::ParsedArgs(const Args& args, const std::set<std::string>& valued,
                       const std::set<std::string>& switches) {
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (valued.count(a)) {
      if (i + 1 >= args.size()) throw UsageError{"option " + a + " needs a value"};
      values_[a] = args[++i];
    } else if (switches.count(a)) {
      switches_.insert(a);
    } else if (a.size() > 1 && a[0] == '-') {
      throw UsageError{"unknown option " + a};
    } else {
      positional_.push_back(a);
    }
  }
}

std::optional<std::string> ParsedArgs::value(const std::string& name) const {
  auto it = values_.find(name);
  if (it == values_.end()) return std::nullopt;
  return it->second;
}

bool ParsedArgs::has(const std::string& name) const { return switches_.count(name) > 0; }

const std::string& ParsedArgs::only_positional(const char* what) const {
  if (positional_.size() != 1)
    throw UsageError{std::string("expected exactly one ") + what + ", got " + std::to_string(positional_.size()) + " arguments"};
  return positional_[0];
}

std::string ParsedArgs::required(const std::string& name) const {
  auto v = value(name);
  if (!v) throw UsageError{"missing required option " + name};
  return *v;
}

}  // namespace otquad::cli
