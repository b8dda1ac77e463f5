// YAML text of outside files (configs, settings) loaded with the guard every reader of them needs.
#pragma once
#include <yaml-cpp/yaml.h>

#include <string>

namespace ha2g {

// The first YAML document of `text`, after checking the parser's event stream: no alias (yaml-cpp turns one
// into a shared node, even one that contains itself, and aliases of aliases expand exponentially), nesting
// at most 16 levels. An alias, deep nesting or a syntax error is an Error naming `source`.
YAML::Node load_yaml_guarded(const std::string& text, const std::string& source);

// The text of a mapping's key; a key that is no plain value (`{[]: 1}`, `? [a]`) is an Error naming
// `source` (yaml-cpp's own conversion throws an exception of its own, which nothing catches).
std::string yaml_key(const YAML::Node& key, const std::string& source);

}  // namespace ha2g
