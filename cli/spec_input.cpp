#include "cli/spec_input.h"

#include "cli/json_file.h"
#include "codec/spec_json.h"
#include "core/common/errors.h"

namespace otquad::cli {

PipelineSpec read_spec(const std::string& path, const PolygonSoup& soup) {
  const codec::SpecParse parsed = codec::parse_spec(read_text_file(path));
  if (!parsed.spec) throw InputError("invalid-spec", path + ": " + codec::describe(parsed.errors));
  const auto errors = codec::check_spec_against_mesh(*parsed.spec, soup);
  if (!errors.empty()) throw InputError("invalid-spec", path + ": " + codec::describe(errors));
  return *parsed.spec;
}

}  // namespace otquad::cli
