// Error helpers (see error.h).
#include "common/error.h"

#include <sstream>
#include <vector>

namespace ha2g {

void fail(const std::string& where, const std::string& what) { throw Error(where, what); }

std::string shape_str(const std::vector<int64_t>& shape) {
  std::ostringstream s;
  s << "[";
  for (size_t i = 0; i < shape.size(); ++i) s << (i ? ", " : "") << shape[i];
  s << "]";
  return s.str();
}

}  // namespace ha2g
