#include "ess/io/params_file.hpp"

#include "ess/common/error.hpp"
#include "ess/io/fs.hpp"

#include <algorithm>
#include <filesystem>
#include <vector>

namespace fs = std::filesystem;

namespace ess::io {
namespace {

params::Document readRecursive(const std::string& path, std::vector<std::string>& stack, const std::string& from,
                               int from_line) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    if (!from.empty()) throw ParseError(from, from_line, "@include " + path + ": no such parameter file");
    throw IoError(path + ": parameter file not found");
  }
  const std::string canon = fs::weakly_canonical(path, ec).string();
  if (std::find(stack.begin(), stack.end(), canon) != stack.end())
    throw ParseError(from, from_line, "@include " + path + ": an include cycle");
  stack.push_back(canon);
  std::vector<std::pair<std::string, int>> includes;
  const params::Document own = params::Document::parse(readFile(path), path, &includes);
  params::Document all;
  for (const auto& [target, line] : includes) {
    const fs::path p = fs::path(target).is_absolute() ? fs::path(target) : fs::path(path).parent_path() / target;
    all.merge(readRecursive(p.lexically_normal().string(), stack, path, line));
  }
  all.merge(own);
  all.setMainFile(path);
  stack.pop_back();
  return all;
}

}  // namespace

params::Document readParamsFile(const std::string& path) {
  std::vector<std::string> stack;
  return readRecursive(path, stack, "", 0);
}

params::Document loadParams(const std::string& path, const params::Schema& schema) {
  params::Document doc = readParamsFile(path);
  schema.apply(doc);
  doc.rejectUnused(schema.known());
  return doc;
}

}  // namespace ess::io
