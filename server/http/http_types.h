#pragma once
// The server's own request/response types: handlers, the router and the tests use these, and only
// server/http/http_server.cpp translates them to and from cpp-httplib (so an upgrade of the HTTP
// library touches one file).
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace otquad::server {

// One part of a multipart/form-data body.
struct HttpPart {
  std::string name;          // the form field name ("mesh", "spec")
  std::string filename;      // as sent by the client (never used to build a path)
  std::string content_type;
  std::string content;
};

struct HttpRequest {
  std::string method;       // "GET", "POST", ...
  std::string path;         // without the query string
  std::string remote_addr;  // the peer's address (never taken from a header)
  std::vector<std::pair<std::string, std::string>> headers;  // names lower-case
  std::multimap<std::string, std::string> query;
  std::string body;               // empty for multipart requests (see parts)
  std::vector<HttpPart> parts;    // multipart/form-data parts in arrival order
  std::string request_id;         // assigned by the server for logs and problem answers

  // Case-insensitive header lookup.
  std::optional<std::string> header(std::string_view name) const;
  std::optional<std::string> query_value(const std::string& name) const;
  const HttpPart* part(std::string_view name) const;
};

// Writes one chunk; returns false once the client has gone away.
using ChunkWriter = std::function<bool(std::string_view)>;
// Called repeatedly while the stream is open: writes zero or more chunks and returns false when
// the stream is complete (or the writer reported a gone client).
using StreamProducer = std::function<bool(const ChunkWriter&)>;

struct HttpResponse {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
  StreamProducer stream;               // set: chunked body produced on demand (SSE)
  std::function<void()> on_stream_end; // called once when a stream ends for any reason
  std::string file_path;               // set: the body is this file, read from disk in pieces

  void set_header(std::string name, std::string value);
  std::optional<std::string> header(std::string_view name) const;
};

}  // namespace otquad::server
