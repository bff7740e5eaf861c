// otquad-server: wires configuration, the core pipeline and the service together (nothing else).
#include <pthread.h>
#include <signal.h>

#include <cstdlib>
#include <iostream>
#include <thread>

#include <spdlog/spdlog.h>

#include "server/app.h"
#include "server/config.h"
#include "server/pipeline_binding.h"

int main(int argc, char** argv) {
  using namespace otquad::server;
  // Signals go to one thread (sigwait) only: block them before any thread starts.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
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
      int sig = 0;
      sigwait(&signals, &sig);
      spdlog::info("signal {} received", sig);
      app.shutdown();
    });
    app.run();
    // The listener also stops without a signal (fatal socket error): wake the signal thread.
    pthread_kill(signal_thread.native_handle(), SIGTERM);
  } catch (const std::exception& e) {
    spdlog::critical("otquad-server cannot start: {}", e.what());
    return 1;
  }
  return 0;
}
