#pragma once
// Progress reporting and cancellation, passed into every long-running core function as arguments
// (no global state: two jobs may run at once in one process).
#include <functional>
#include <stop_token>
#include <string>

#include "core/common/errors.h"

namespace otquad {

struct ProgressEvent {
  std::string stage;    // "load", "check", "conformal", "ot", "quads", "smoothing", "trim", "write"
  int iteration = 0;    // Newton iteration within the stage (0 when not iterative)
  double error = 0.0;   // the stage's current convergence measure (0 when not iterative)
};

// May be empty. Called from the thread running the stage; must be cheap and must not throw.
using ProgressSink = std::function<void(const ProgressEvent&)>;

inline void report_progress(const ProgressSink& sink, ProgressEvent event) {
  if (sink) sink(event);
}

// Throws Cancelled when a stop was requested. Call once per iteration.
inline void throw_if_stopped(const std::stop_token& stop) {
  if (stop.stop_requested()) throw Cancelled();
}

}  // namespace otquad
