// The contract in proto/: every example under proto/examples/<schema>/valid passes its schema,
// every one under invalid/ fails it; the OpenAPI document names every schema.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "tests/server/schema_check.h"

namespace fs = std::filesystem;
using otquad::testing::proto_dir;
using otquad::testing::schema_errors;

TEST_CASE("proto: valid examples pass and invalid examples fail their schema") {
  int checked = 0;
  for (const char* schema : {"density_spec", "job", "problem", "report", "trace"}) {
    fs::path base = fs::path(proto_dir()) / "examples" / schema;
    int valid = 0, invalid = 0;
    for (const char* kind : {"valid", "invalid"}) {
      for (const auto& e : fs::directory_iterator(base / kind)) {
        std::ifstream in(e.path());
        auto doc = nlohmann::json::parse(in);
        auto errors = schema_errors(schema, doc);
        bool expect_valid = std::string(kind) == "valid";
        CHECK_MESSAGE(errors.empty() == expect_valid,
                      e.path().string() << (errors.empty() ? " passed" : " failed: " + errors.front()));
        (expect_valid ? valid : invalid)++;
        ++checked;
      }
    }
    CHECK_MESSAGE(valid >= 1, schema);
    CHECK_MESSAGE(invalid >= 1, schema);
  }
  CHECK(checked >= 20);
}

TEST_CASE("proto: openapi.yaml references every schema and documents every problem type") {
  std::ifstream in(proto_dir() + "/openapi.yaml");
  std::stringstream s;
  s << in.rdbuf();
  std::string text = s.str();
  for (const char* schema : {"density_spec", "job", "problem", "report", "trace"})
    CHECK_MESSAGE(text.find(std::string("schemas/") + schema + ".schema.json") != std::string::npos, schema);
  for (const char* slug : {"malformed-request", "unauthorized", "not-found", "not-finished", "length-required",
                           "payload-too-large", "mesh-too-large", "unsupported-encoding",
                           "unsupported-mesh-format", "invalid-spec", "invalid-mesh", "queue-full", "draining"})
    CHECK_MESSAGE(text.find(std::string("| ") + slug + " |") != std::string::npos, slug);
}
