// Locating and loading the page's files and three.js (see assets.h).
#include "serve/assets.h"

#include <cstdlib>
#include <filesystem>

#include "common/atomic_file.h"
#include "common/runtime.h"

#ifndef HA2G_SOURCE_WEB_DIR
#define HA2G_SOURCE_WEB_DIR ""
#endif

namespace ha2g::serve {
namespace fs = std::filesystem;

namespace {

const char* type_of(const std::string& name) {
  auto ends = [&](const char* x) {
    const std::string s(x);
    return name.size() >= s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0;
  };
  if (ends(".html")) return "text/html; charset=utf-8";
  if (ends(".js")) return "application/javascript; charset=utf-8";  // not compressed (see server.cpp)
  if (ends(".css")) return "text/css; charset=utf-8";
  return "application/octet-stream";
}

// The first folder of `dirs` that holds `probe`.
std::string first_with(const std::vector<std::string>& dirs, const std::string& probe) {
  std::error_code ec;
  for (const auto& d : dirs)
    if (fs::is_regular_file(fs::path(d) / probe, ec)) return d;
  return "";
}

}  // namespace

const Asset* Assets::find(const std::string& url_path) const {
  auto it = files_.find(url_path);
  return it == files_.end() ? nullptr : &it->second;
}

std::string Assets::missing_message(const std::string& url_path) const {
  auto join = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
    return s;
  };
  if (url_path.rfind("/vendor/", 0) == 0)
    return "three.js is not installed (looked in " + join(three_tried_) +
           "; apt-get install libjs-three or pass --three-dir); the page falls back to a 2D view";
  return "the page's files were not found (looked in " + join(web_tried_) + "; pass --web-dir or set HA2G_WEB_DIR)";
}

Assets load_assets(const std::string& web_dir, const std::string& three_dir) {
  Assets a;
  const char* env_web = std::getenv("HA2G_WEB_DIR");
  a.web_tried_ = !web_dir.empty()              ? std::vector<std::string>{web_dir}
                 : (env_web && *env_web) ? std::vector<std::string>{env_web}
                                         : data_dirs("web", HA2G_SOURCE_WEB_DIR);
  a.web_dir_ = first_with(a.web_tried_, "index.html");
  if (!a.web_dir_.empty())
    for (const char* f : {"index.html", "app.js", "style.css"}) {
      const fs::path p = fs::path(a.web_dir_) / f;
      std::error_code ec;
      if (fs::is_regular_file(p, ec)) a.files_["/" + std::string(f)] = {read_file(p.string(), 16u << 20), type_of(f)};
    }

  const char* env_three = std::getenv("HA2G_THREE_DIR");
  a.three_tried_ = !three_dir.empty()              ? std::vector<std::string>{three_dir}
                   : (env_three && *env_three) ? std::vector<std::string>{env_three}
                                               : std::vector<std::string>{"/usr/share/javascript/three"};
  a.three_dir_ = first_with(a.three_tried_, "build/three.min.js");
  if (!a.three_dir_.empty()) {
    const fs::path base(a.three_dir_);
    a.files_["/vendor/three.min.js"] = {read_file((base / "build/three.min.js").string(), 64u << 20), type_of(".js")};
    // OrbitControls ships in the examples of the same release (global-script build).
    const fs::path orbit = base / "examples/js/controls/OrbitControls.js";
    std::error_code ec;
    if (fs::is_regular_file(orbit, ec))
      a.files_["/vendor/OrbitControls.js"] = {read_file(orbit.string(), 16u << 20), type_of(".js")};
  }
  return a;
}

}  // namespace ha2g::serve
