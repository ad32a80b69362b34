#include "dshumanoid/io/yaml_checks.hpp"
#include "dshumanoid/io/file_not_found.hpp"

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace dshumanoid {

std::string read_yaml_file(const std::string& path, const std::string& what) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw FileNotFound(what + ": no such file '" + path + "'");
  if (fs::is_directory(st)) throw std::invalid_argument(what + ": '" + path + "' is a directory, not a YAML file");
  if (!fs::is_regular_file(st)) throw std::invalid_argument(what + ": '" + path + "' is not a regular file");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::invalid_argument(what + ": cannot read '" + path + "'");
  std::stringstream ss;
  ss << f.rdbuf();  // an empty file gives an empty text
  return ss.str();
}

void reject_duplicate_keys(const YAML::Node& root, const std::string& where) {
  // iterative: a deeply nested document must not exhaust the stack
  std::vector<YAML::Node> stack{root};
  while (!stack.empty()) {
    const YAML::Node n = stack.back();
    stack.pop_back();
    if (n.IsMap()) {
      std::map<std::string, int> line;  // key -> 1-based line of its first occurrence
      for (const auto& kv : n) {
        const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : yaml_repr(kv.first);
        const int l = kv.first.Mark().line + 1;
        const auto [it, inserted] = line.emplace(key, l);
        if (!inserted)
          throw std::invalid_argument(where + ": key '" + key + "' appears twice (lines " + std::to_string(it->second) +
                                      " and " + std::to_string(l) + ")");
        stack.push_back(kv.second);
      }
    } else if (n.IsSequence()) {
      for (const auto& c : n) stack.push_back(c);
    }
  }
}

std::string yaml_repr(const YAML::Node& n) {
  if (n.IsScalar() && n.Tag() == "!") return "'" + n.Scalar() + "' (a quoted string)";
  YAML::Emitter e;
  e << YAML::Flow << n;
  return e.c_str();
}

}  // namespace dshumanoid
