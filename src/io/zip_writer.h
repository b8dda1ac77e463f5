// ZIP archives built in memory (stored or deflated members) with libzip: .npz images, test and fuzz seeds.
#pragma once
#include <string>
#include <utility>
#include <vector>

namespace ha2g {

// The bytes of a ZIP archive holding `files` (name → content) in order. Error on a libzip failure.
std::string zip_archive(const std::vector<std::pair<std::string, std::string>>& files, bool deflate);

}  // namespace ha2g
