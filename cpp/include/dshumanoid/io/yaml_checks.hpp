#pragma once
// Checks every YAML loader of the library shares: the file is a readable regular file, no mapping
// repeats a key (yaml-cpp would keep one of them silently), and scalars are shown as written
// (quoted ones with their quotes) in error messages.

#include <string>

#include <yaml-cpp/yaml.h>

namespace dshumanoid {

/// The text of a YAML file; std::invalid_argument "<what>: ..." when path does not exist, is a
/// directory or another non-regular file, or cannot be read.
std::string read_yaml_file(const std::string& path, const std::string& what);

/// std::invalid_argument "<where>: key 'k' appears twice (lines a and b)" for the first mapping
/// (at any depth under node) that repeats a key.
void reject_duplicate_keys(const YAML::Node& node, const std::string& where);

/// The node as written: a quoted scalar with its quotes, a sequence or mapping in flow style.
std::string yaml_repr(const YAML::Node& node);

}  // namespace dshumanoid
