// In-memory ZIP writing with libzip (see zip_writer.h).
#include "io/zip_writer.h"

#include <zip.h>

#include "common/error.h"

namespace ha2g {

std::string zip_archive(const std::vector<std::pair<std::string, std::string>>& files, bool deflate) {
  zip_error_t er;
  zip_error_init(&er);
  zip_source_t* src = zip_source_buffer_create(nullptr, 0, 0, &er);
  if (!src) fail("zip", "cannot create an archive in memory");
  zip_source_keep(src);
  zip_t* z = zip_open_from_source(src, ZIP_TRUNCATE, &er);
  bool ok = z != nullptr;
  for (const auto& [name, data] : files) {
    if (!ok) break;
    zip_source_t* s = zip_source_buffer(z, data.data(), data.size(), 0);
    const zip_int64_t idx = s ? zip_file_add(z, name.c_str(), s, ZIP_FL_OVERWRITE) : -1;
    if (idx < 0) {
      if (s) zip_source_free(s);
      ok = false;
      break;
    }
    ok = zip_set_file_compression(z, zip_uint64_t(idx), deflate ? ZIP_CM_DEFLATE : ZIP_CM_STORE, 0) == 0;
  }
  // The member buffers must stay alive until zip_close has written them.
  if (z && (ok ? zip_close(z) != 0 : (zip_discard(z), true))) ok = false;
  std::string out;
  if (ok && zip_source_open(src) == 0) {
    char buf[4096];
    zip_int64_t n;
    while ((n = zip_source_read(src, buf, sizeof buf)) > 0) out.append(buf, size_t(n));
    zip_source_close(src);
  } else {
    ok = false;
  }
  zip_source_free(src);
  zip_error_fini(&er);
  if (!ok) fail("zip", "cannot write the archive in memory");
  return out;
}

}  // namespace ha2g
