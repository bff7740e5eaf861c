#pragma once
// Raw HTTP/1.1 over a loopback socket, for requests an HTTP client library will not send
// (lying Content-Length, chunked uploads, compressed bodies) and for SSE without a client.
#include <string>

namespace otquad::testing {

struct RawResponse {
  int status = 0;       // 0: no answer within the timeout
  std::string head;     // status line and headers
  std::string body;     // whatever arrived before close/timeout
};

// Sends `request` bytes to 127.0.0.1:`port`, reads until the peer closes or `timeout_ms` passes.
RawResponse raw_request(int port, const std::string& request, int timeout_ms = 5000);

// A TCP port that was free a moment ago on 127.0.0.1.
int free_port();

}  // namespace otquad::testing
