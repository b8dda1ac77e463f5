// The browser page's files (web/) and three.js (Debian's libjs-three), found at start-up next to the
// binary, in the install's share folder or in the source tree, and held in memory: nothing is fetched
// from the network, and no request path ever reaches the file system.
#pragma once
#include <map>
#include <string>
#include <vector>

namespace ha2g::serve {

struct Asset {
  std::string body, content_type;
};

class Assets {
 public:
  // By URL path: /index.html, /app.js, /style.css, /vendor/three.min.js, /vendor/OrbitControls.js.
  const Asset* find(const std::string& url_path) const;
  bool page_found() const { return files_.count("/index.html") > 0; }
  bool three_found() const { return files_.count("/vendor/three.min.js") > 0; }
  // Why a file is missing (the places looked at).
  std::string missing_message(const std::string& url_path) const;
  const std::string& web_dir() const { return web_dir_; }
  const std::string& three_dir() const { return three_dir_; }

  friend Assets load_assets(const std::string& web_dir, const std::string& three_dir);

 private:
  std::map<std::string, Asset> files_;
  std::string web_dir_, three_dir_;
  std::vector<std::string> web_tried_, three_tried_;
};

// `web_dir` empty: $HA2G_WEB_DIR, then data_dirs("web", <source tree>/web). `three_dir` empty:
// $HA2G_THREE_DIR, then /usr/share/javascript/three. Missing files are not an error (the API works without
// the page; the page draws with a 2D canvas without three.js).
Assets load_assets(const std::string& web_dir, const std::string& three_dir);

}  // namespace ha2g::serve
