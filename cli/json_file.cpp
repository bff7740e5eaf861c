#include "cli/json_file.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "core/common/errors.h"

namespace otquad::cli {

void write_json_file(const std::string& path, const nlohmann::json& document) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp);
    if (!out) throw InputError("io-error", "cannot write " + path + ": " + std::strerror(errno));
    out << document.dump(2) << "\n";
    if (!out) throw InputError("io-error", "cannot write " + path);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw InputError("io-error", "cannot write " + path + ": " + std::strerror(errno));
}

std::string read_text_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("io-error", "cannot read " + path + ": " + std::strerror(errno));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

}  // namespace otquad::cli
