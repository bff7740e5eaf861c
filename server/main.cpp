// otquad-server: wires configuration, the core pipeline and the service together (nothing else).
#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <iostream>
#include <thread>

#include <spdlog/spdlog.h>

#include "app/process_memory.h"
#include "server/app.h"
#include "server/config.h"
#include "server/pipeline_binding.h"

namespace {

// SIGTERM/SIGINT -> one byte on this pipe, read by the shutdown thread. Not sigwait with blocked
// signals: OpenBLAS starts its thread pool in a library constructor before main, so those threads
// keep the signals unblocked and a blocked-mask scheme lets the default action kill the process.
int g_signal_pipe[2] = {-1, -1};

extern "C" void on_stop_signal(int sig) {
  unsigned char byte = static_cast<unsigned char>(sig);
  [[maybe_unused]] ssize_t n = ::write(g_signal_pipe[1], &byte, 1);  // async-signal-safe
}

}  // namespace

int main(int argc, char** argv) {
  using namespace otquad::server;
  // Big solver blocks stay in the heap (the worker trims it after each job, pipeline_binding.cpp).
  otquad::app::configure_process_memory(argv);
  if (::pipe2(g_signal_pipe, O_CLOEXEC) != 0) return 1;
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
  signal(SIGPIPE, SIG_IGN);

  ConfigResult parsed = parse_config(std::vector<std::string>(argv + 1, argv + argc), [](const std::string& name) {
    const char* v = std::getenv(name.c_str());
    return v ? std::optional<std::string>(v) : std::nullopt;
  });
  if (!parsed.config) {
    (parsed.exit_code == 0 ? std::cout : std::cerr) << parsed.message << (parsed.exit_code ? "\n" : "");
    return parsed.exit_code;
  }
  spdlog::set_level(spdlog::level::from_str(parsed.config->log_level));
  try {
    App app(*parsed.config, run_job_with_pipeline, check_upload_with_core);
    if (!app.bind()) {
      spdlog::critical("cannot listen on {}:{}", parsed.config->host, parsed.config->port);
      return 1;
    }
    std::jthread signal_thread([&] {
      unsigned char sig = 0;
      while (::read(g_signal_pipe[0], &sig, 1) < 0 && errno == EINTR) {
      }
      if (sig != 0) spdlog::info("signal {} received", static_cast<int>(sig));
      app.shutdown();
    });
    app.run();
    // The listener also stops without a signal (fatal socket error): wake the shutdown thread.
    on_stop_signal(0);
  } catch (const std::exception& e) {
    spdlog::critical("otquad-server cannot start: {}", e.what());
    return 1;
  }
  return 0;
}
