// libFuzzer target: the .npz reader (ZIP + .npy members) and the SMPL-X motion validation on top of it must
// reject any malformed archive with ha2g::Error — never crash, unpickle, hang or allocate without bound.
#include <cstddef>
#include <cstdint>
#include <string>

#include "common/error.h"
#include "io/npy.h"
#include "io/npz.h"
#include "io/zip_writer.h"
#include "motion/smplx.h"
#include "seeds.h"

namespace {

ha2g::fuzz::Seeds make_seeds() {
  const std::string poses = ha2g::serialize_npy(torch::linspace(-1, 1, 2 * 165).reshape({2, 165}));
  const std::string trans = ha2g::serialize_npy(torch::zeros({2, 3}, torch::kFloat64));
  const std::string fps = ha2g::serialize_npy(torch::tensor(30, torch::kInt32).reshape({}));
  const std::string betas = ha2g::serialize_npy(torch::zeros({10}));
  const std::vector<std::pair<std::string, std::string>> m = {
      {"poses.npy", poses}, {"trans.npy", trans}, {"betas.npy", betas}, {"mocap_frame_rate.npy", fps}};
  return {{"smplx_stored.npz", ha2g::zip_archive(m, false)}, {"smplx_deflate.npz", ha2g::zip_archive(m, true)}};
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  ha2g::fuzz::write_seeds_if_asked(make_seeds());
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  ha2g::NpzLimits lim;
  lim.max_members = 64;
  lim.max_member_bytes = 1 << 22;
  try {
    ha2g::NpzReader z = ha2g::NpzReader::from_memory(std::string(reinterpret_cast<const char*>(data), size), "fuzz.npz", lim);
    for (const auto& n : z.names()) {
      try {
        (void)z.array(n);
      } catch (const ha2g::Error&) {
      }
      try {
        (void)z.text(n);
      } catch (const ha2g::Error&) {
      }
    }
    ha2g::motion::SmplxMotion m = ha2g::motion::parse_smplx_npz(z);
    (void)ha2g::motion::smplx_to_keypoints(m, ha2g::motion::smplx_rest_skeleton(), ha2g::ted_expressive());
  } catch (const ha2g::Error&) {
  }
  return 0;
}
