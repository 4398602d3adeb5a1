#include "ess/pipeline/world_generate.hpp"
#include "ess/io/params_file.hpp"

namespace ess::pipeline {

GenerateOptions readGenerateOptions(const std::string& path, GenerateOptions o) {
  params::Schema s;
  declare(s, o);
  const auto doc = io::loadParams(path, s);
  if (!doc.hasSection("generate")) throw ParseError(path, 0, "no [generate] section");
  return o;
}

}  // namespace ess::pipeline
