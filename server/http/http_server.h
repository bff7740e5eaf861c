#pragma once
// The HTTP listener: the only place that knows cpp-httplib. Every request goes through
//   guard   (headers only, before the body is read: size/encoding/readiness checks), then
//   handler (the whole request, multipart parts parsed),
// and any exception or library-level error becomes the answer of `error_response`, so no
// library or exception text reaches a client.
#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "server/http/http_types.h"

namespace otquad::server {

struct HttpServerOptions {
  std::string host = "127.0.0.1";
  int port = 8080;                     // 0: any free port (see HttpServer::port)
  int threads = 32;                    // connection threads (an open SSE stream holds one)
  std::size_t max_payload_bytes = 64u << 20;  // the library's own cap (the guard answers first)
  int read_timeout_s = 30, write_timeout_s = 30;
  int keep_alive_max_count = 10000, keep_alive_timeout_s = 5;
};

struct HttpHooks {
  // Runs before the body is read; an answer here is final (the body is never read).
  std::function<std::optional<HttpResponse>(const HttpRequest&)> guard;
  std::function<HttpResponse(const HttpRequest&)> handler;
  // The answer for a status the library produced itself (400 unparsable request, 413, ...) and
  // for a throwing handler (status 500; `what` is for the log only).
  std::function<HttpResponse(const HttpRequest&, int status, const std::string& what)> error_response;
};

class HttpServer {
 public:
  HttpServer(HttpServerOptions options, HttpHooks hooks);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  bool bind();      // false when the address cannot be bound
  int port() const; // the bound port
  void run();       // serves until stop(); call after bind()
  void stop();      // thread-safe; open streams end at their next write

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace otquad::server
