#pragma once
// Typed exceptions of the core library. Expected outcomes (a mesh that fails validation, a spec
// with errors) are returned as reports; these are for broken contracts and solver failures.
#include <stdexcept>
#include <string>

namespace otquad {

// The caller's input is unusable. `code` is a stable rule code (e.g. "parse-error").
class InputError : public std::runtime_error {
 public:
  InputError(std::string code, const std::string& message)
      : std::runtime_error(message), code_(std::move(code)) {}
  const std::string& code() const { return code_; }

 private:
  std::string code_;
};

// A numerical stage could not produce a valid result. `stage` names it ("conformal", "ot", ...).
class SolverError : public std::runtime_error {
 public:
  SolverError(std::string stage, const std::string& message)
      : std::runtime_error(message), stage_(std::move(stage)) {}
  const std::string& stage() const { return stage_; }

 private:
  std::string stage_;
};

// The caller's stop token fired (cancel or deadline). Thrown between iterations only.
class Cancelled : public std::runtime_error {
 public:
  Cancelled() : std::runtime_error("cancelled") {}
};

}  // namespace otquad
