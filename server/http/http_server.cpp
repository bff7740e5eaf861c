#include "server/http/http_server.h"

#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cstdio>
#include <fstream>

namespace otquad::server {
namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

HttpRequest convert_headers(const httplib::Request& req, std::atomic<unsigned long long>& counter) {
  HttpRequest out;
  out.method = req.method;
  out.path = req.path;
  out.remote_addr = req.remote_addr;  // the socket's peer; a REMOTE_ADDR header is ignored
  out.headers.reserve(req.headers.size());
  for (const auto& [name, value] : req.headers) {
    std::string key = lower(name);
    // httplib adds these pseudo-headers itself; a client could also send them.
    if (key == "remote_addr" || key == "remote_port" || key == "local_addr" || key == "local_port")
      continue;
    out.headers.emplace_back(std::move(key), value);
  }
  for (const auto& [name, value] : req.params) out.query.emplace(name, value);
  char id[24];
  std::snprintf(id, sizeof id, "r%llx", counter.fetch_add(1) + 1);
  out.request_id = id;
  return out;
}

void apply(HttpResponse&& r, httplib::Response& res) {
  res.status = r.status;
  for (auto& [name, value] : r.headers) res.set_header(name.c_str(), value);
  if (r.stream) {
    auto producer = std::make_shared<StreamProducer>(std::move(r.stream));
    auto on_end = std::make_shared<std::function<void()>>(std::move(r.on_stream_end));
    res.set_chunked_content_provider(
        r.content_type,
        [producer](std::size_t, httplib::DataSink& sink) {
          bool ok = true;
          ChunkWriter write = [&](std::string_view chunk) {
            if (ok) ok = sink.write(chunk.data(), chunk.size());
            return ok;
          };
          bool more = (*producer)(write);
          if (!ok) return false;  // client gone: the library closes the connection
          if (!more) sink.done();
          return true;
        },
        [on_end](bool) {
          if (*on_end) (*on_end)();
        });
    return;
  }
  if (!r.file_path.empty()) {
    auto file = std::make_shared<std::ifstream>(r.file_path, std::ios::binary);
    file->seekg(0, std::ios::end);
    auto size = static_cast<std::size_t>(std::max<std::streamoff>(0, file->tellg()));
    res.set_content_provider(
        size, r.content_type,
        [file](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
          char buffer[64 * 1024];
          file->seekg(static_cast<std::streamoff>(offset));
          std::size_t n = std::min(length, sizeof buffer);
          file->read(buffer, static_cast<std::streamsize>(n));
          auto got = static_cast<std::size_t>(file->gcount());
          if (got == 0) return false;
          return sink.write(buffer, got);
        });
    return;
  }
  res.set_content(std::move(r.body), r.content_type.c_str());
}

}  // namespace

struct HttpServer::Impl {
  HttpServerOptions options;
  HttpHooks hooks;
  httplib::Server server;
  std::atomic<unsigned long long> request_counter{0};
  int bound_port = 0;

  void handle(const httplib::Request& req, httplib::Response& res) {
    HttpRequest request = convert_headers(req, request_counter);
    if (req.is_multipart_form_data()) {
      for (const auto& [name, file] : req.files)
        request.parts.push_back({file.name, file.filename, file.content_type, file.content});
    } else {
      request.body = req.body;
    }
    HttpResponse response;
    try {
      response = hooks.handler(request);
    } catch (const std::exception& e) {
      response = hooks.error_response(request, 500, e.what());
    } catch (...) {
      response = hooks.error_response(request, 500, "unknown exception");
    }
    apply(std::move(response), res);
  }
};

HttpServer::HttpServer(HttpServerOptions options, HttpHooks hooks) : impl_(new Impl) {
  impl_->options = std::move(options);
  impl_->hooks = std::move(hooks);
  auto& s = impl_->server;
  Impl* impl = impl_.get();
  const int threads = std::max(2, impl_->options.threads);
  s.new_task_queue = [threads] { return new httplib::ThreadPool(static_cast<std::size_t>(threads)); };
  s.set_payload_max_length(impl_->options.max_payload_bytes);
  s.set_read_timeout(impl_->options.read_timeout_s, 0);
  s.set_write_timeout(impl_->options.write_timeout_s, 0);
  s.set_keep_alive_max_count(static_cast<std::size_t>(impl_->options.keep_alive_max_count));
  s.set_keep_alive_timeout(impl_->options.keep_alive_timeout_s);
  s.set_tcp_nodelay(true);

  s.set_pre_routing_handler([impl](const httplib::Request& req, httplib::Response& res) {
    if (!impl->hooks.guard) return httplib::Server::HandlerResponse::Unhandled;
    HttpRequest request = convert_headers(req, impl->request_counter);
    std::optional<HttpResponse> answer;
    try {
      answer = impl->hooks.guard(request);
    } catch (const std::exception& e) {
      answer = impl->hooks.error_response(request, 500, e.what());
    }
    if (!answer) return httplib::Server::HandlerResponse::Unhandled;
    // The body (if any) stays unread: do not reuse the connection.
    answer->set_header("Connection", "close");
    apply(std::move(*answer), res);
    return httplib::Server::HandlerResponse::Handled;
  });
  auto route = [impl](const httplib::Request& req, httplib::Response& res) { impl->handle(req, res); };
  // The router is ours (server/router), so the library sees one catch-all route per method.
  s.Get(".*", route);
  s.Post(".*", route);
  s.Put(".*", route);
  s.Patch(".*", route);
  s.Delete(".*", route);
  s.Options(".*", route);

  s.set_exception_handler([impl](const httplib::Request& req, httplib::Response& res,
                                 std::exception_ptr ep) {
    std::string what = "unknown exception";
    try {
      if (ep) std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    HttpRequest request = convert_headers(req, impl->request_counter);
    res.headers.clear();
    apply(impl->hooks.error_response(request, 500, what), res);
  });
  s.set_error_handler(httplib::Server::HandlerWithResponse([impl](const httplib::Request& req,
                                                                  httplib::Response& res) {
    // Our own error answers carry a body already; only the library's bare statuses are filled.
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
    HttpRequest request = convert_headers(req, impl->request_counter);
    apply(impl->hooks.error_response(request, res.status, ""), res);
    return httplib::Server::HandlerResponse::Handled;
  }));
}

HttpServer::~HttpServer() { stop(); }

bool HttpServer::bind() {
  auto& o = impl_->options;
  if (o.port == 0) {
    impl_->bound_port = impl_->server.bind_to_any_port(o.host);
    return impl_->bound_port > 0;
  }
  if (!impl_->server.bind_to_port(o.host, o.port)) return false;
  impl_->bound_port = o.port;
  return true;
}

int HttpServer::port() const { return impl_->bound_port; }

void HttpServer::run() { impl_->server.listen_after_bind(); }

void HttpServer::stop() { impl_->server.stop(); }

}  // namespace otquad::server
