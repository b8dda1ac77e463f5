// Which outside motion formats a path names, by extension only: header-only so parsers (the clip manifest)
// can ask without linking the motion readers.
#pragma once
#include <cctype>
#include <string>

namespace ha2g::motion {

// The lower-case extension without the dot ("" when none; a dot in a folder name does not count).
inline std::string lower_ext(const std::string& path) {
  const auto dot = path.find_last_of('.');
  const auto slash = path.find_last_of('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string e = path.substr(dot + 1);
  for (char& c : e) c = char(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

// True for the outside formats of motion/convert: .bvh and .npz (case-insensitive).
inline bool is_motion_file(const std::string& path) {
  const std::string e = lower_ext(path);
  return e == "bvh" || e == "npz";
}

}  // namespace ha2g::motion
