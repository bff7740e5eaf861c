#include "tests/server/schema_check.h"

#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>

#include <valijson/adapters/nlohmann_json_adapter.hpp>
#include <valijson/schema.hpp>
#include <valijson/schema_parser.hpp>
#include <valijson/validation_results.hpp>
#include <valijson/validator.hpp>

namespace otquad::testing {

std::string proto_dir() { return std::string(OTQUAD_SOURCE_DIR) + "/proto"; }

std::vector<std::string> schema_errors(const std::string& schema, const nlohmann::json& document) {
  static std::mutex mutex;
  static std::map<std::string, std::unique_ptr<valijson::Schema>> cache;
  std::lock_guard lock(mutex);
  auto& slot = cache[schema];
  if (!slot) {
    std::ifstream in(proto_dir() + "/schemas/" + schema + ".schema.json");
    if (!in) throw std::runtime_error("no schema " + schema);
    nlohmann::json schema_doc = nlohmann::json::parse(in);
    slot = std::make_unique<valijson::Schema>();
    valijson::SchemaParser parser;
    valijson::adapters::NlohmannJsonAdapter adapter(schema_doc);
    parser.populateSchema(adapter, *slot);
  }
  valijson::Validator validator;
  valijson::ValidationResults results;
  valijson::adapters::NlohmannJsonAdapter target(document);
  std::vector<std::string> out;
  if (!validator.validate(*slot, target, &results)) {
    valijson::ValidationResults::Error e;
    while (results.popError(e)) {
      std::string where;
      for (const auto& c : e.context) where += c;
      out.push_back(where + ": " + e.description);
    }
    if (out.empty()) out.push_back("invalid");
  }
  return out;
}

}  // namespace otquad::testing
