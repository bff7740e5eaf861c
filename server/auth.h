#pragma once
// Optional API keys: a file with one key per line, `name:token` or just `token` (blank lines and
// lines starting with '#' ignored). A job belongs to the owner name of the key that created it.
#include <optional>
#include <string>
#include <vector>

namespace otquad::server {

class ApiKeys {
 public:
  ApiKeys() = default;  // disabled: everyone is the anonymous owner ""
  // Throws std::runtime_error when the file cannot be read or holds no key.
  static ApiKeys load(const std::string& path);
  static ApiKeys from_text(const std::string& text);

  bool enabled() const { return !keys_.empty(); }
  // The owner for an `Authorization` header value ("Bearer <token>"), or nothing when invalid.
  std::optional<std::string> owner_for(const std::optional<std::string>& authorization) const;

 private:
  struct Key {
    std::string owner, token;
  };
  std::vector<Key> keys_;
};

}  // namespace otquad::server
