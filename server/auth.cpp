#include "server/auth.h"

#include <fstream>
#include <sstream>
#include <stdexcept>

#include "server/ids.h"

namespace otquad::server {
namespace {

std::string trim(const std::string& s) {
  auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

// Compares without an early exit so the time taken does not reveal a matching prefix.
bool equal_constant_time(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i % (b.empty() ? 1 : b.size())]);
  return diff == 0 && !b.empty();
}

}  // namespace

ApiKeys ApiKeys::from_text(const std::string& text) {
  ApiKeys keys;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    line = trim(line);
    if (line.empty() || line[0] == '#') continue;
    Key k;
    if (auto colon = line.find(':'); colon != std::string::npos) {
      k.owner = trim(line.substr(0, colon));
      k.token = trim(line.substr(colon + 1));
    } else {
      k.token = line;
      k.owner = "key-" + hex64(fnv1a64(line)).substr(0, 12);
    }
    if (!k.token.empty() && !k.owner.empty()) keys.keys_.push_back(k);
  }
  return keys;
}

ApiKeys ApiKeys::load(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read the API key file " + path);
  std::ostringstream s;
  s << in.rdbuf();
  ApiKeys keys = from_text(s.str());
  if (!keys.enabled()) throw std::runtime_error("the API key file " + path + " holds no key");
  return keys;
}

std::optional<std::string> ApiKeys::owner_for(const std::optional<std::string>& authorization) const {
  if (!enabled()) return std::string();
  if (!authorization) return std::nullopt;
  const std::string prefix = "Bearer ";
  if (authorization->size() <= prefix.size() ||
      authorization->compare(0, prefix.size(), prefix) != 0)
    return std::nullopt;
  std::string token = trim(authorization->substr(prefix.size()));
  // Every key is compared (no early exit), so timing does not tell which key is close.
  std::size_t found = keys_.size();
  for (std::size_t i = 0; i < keys_.size(); ++i)
    if (equal_constant_time(token, keys_[i].token) && found == keys_.size()) found = i;
  if (found == keys_.size()) return std::nullopt;
  return keys_[found].owner;
}

}  // namespace otquad::server
