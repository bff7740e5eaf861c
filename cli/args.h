#pragma once
// A tiny command-line reader: positional arguments plus `--flag value` and `--switch` options.
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "cli/commands.h"

namespace otquad::cli {

// Thrown for a malformed command line; main prints it with the usage and exits 1.
struct UsageError {
  std::string message;
};

class ParsedArgs {
 public:
  // `valued` are the options that take a value (e.g. "-o", "--spec"); `switches` take none.
  ParsedArgs(const Args& args, const std::set<std::string>& valued, const std::set<std::string>& switches);

  const std::vector<std::string>& positional() const { return positional_; }
  std::optional<std::string> value(const std::string& name) const;
  bool has(const std::string& name) const;
  // The single required positional argument (e.g. the mesh path) or a UsageError.
  const std::string& only_positional(const char* what) const;
  std::string required(const std::string& name) const;

 private:
  std::vector<std::string> positional_;
  std::map<std::string, std::string> values_;
  std::set<std::string> switches_;
};

}  // namespace otquad::cli
