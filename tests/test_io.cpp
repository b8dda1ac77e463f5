// Unit tests of io/: safetensors and npy round trips and hostile-input validation.
#include <torch/torch.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "common/error.h"
#include "io/npy.h"
#include "io/safetensors.h"
#include "testing.h"

using namespace ha2g;

namespace {
std::string header_file(const std::string& json, const std::string& data = "") {
  std::string h = json;
  uint64_t n = h.size();
  std::string out;
  for (int i = 0; i < 8; ++i) out.push_back(char((n >> (8 * i)) & 0xff));
  return out + h + data;
}
}  // namespace

TEST(Safetensors, RoundTripAllDtypes) {
  std::map<std::string, torch::Tensor> t{
      {"a", torch::randn({2, 3})},
      {"b", torch::arange(5, torch::kInt64)},
      {"c", torch::randn({4}).to(torch::kFloat16)},
      {"d", torch::randn({1, 2, 3}, torch::kFloat64)},
      {"e", torch::tensor(3.5)},
      {"f", torch::zeros({0, 3})},
      {"g", torch::tensor({true, false})},
  };
  std::string bytes = serialize_safetensors(t, {{"k", "v"}});
  ASSERT_EQ((bytes.size() - 8) % 1, 0u);
  TensorFile f = parse_safetensors(bytes, "mem");
  EXPECT_EQ(f.metadata.at("k"), "v");
  for (auto& [k, v] : t) {
    ASSERT_TRUE(f.has(k)) << k;
    EXPECT_EQ(f.at(k).scalar_type(), v.scalar_type()) << k;
    EXPECT_TRUE(torch::equal(f.at(k), v)) << k;
  }
  // header padded to a multiple of 8
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | uint8_t(bytes[i]);
  EXPECT_EQ(n % 8, 0u);
}

TEST(Safetensors, RejectsHostileInput) {
  auto bad = [](const std::string& bytes) {
    EXPECT_THROW(parse_safetensors(bytes, "x.safetensors"), Error) << bytes.substr(8);
  };
  bad("");
  bad(std::string("\x01\x00\x00", 3));
  bad(std::string("\xff\xff\xff\xff\xff\xff\xff\x7f", 8) + "{}");   // huge header length
  bad(header_file("{not json"));
  bad(header_file("[]"));
  bad(header_file(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})", "1234"));      // out of range
  bad(header_file(R"({"a":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})", "12345678"));  // size mismatch
  bad(header_file(R"({"a":{"dtype":"X9","shape":[2],"data_offsets":[0,8]}})", "12345678"));   // dtype
  bad(header_file(R"({"a":{"dtype":"F32","shape":[-1],"data_offsets":[0,8]}})", "12345678"));
  bad(header_file(R"({"a":{"dtype":"F32","shape":[4294967296,4294967296,4294967296],"data_offsets":[0,8]}})", "12345678"));
  bad(header_file(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},"b":{"dtype":"F32","shape":[2],"data_offsets":[4,12]}})",
                  "123456789012"));  // overlap
  bad(header_file(R"({"a":{"dtype":"F32","shape":[2]}})", "12345678"));
  bad(header_file(R"({"__metadata__":{"k":1}})"));
}

TEST(Safetensors, AtomicSaveAndLoad) {
  std::string d = test::temp_dir("st");
  std::string p = d + "/m.safetensors";
  save_safetensors(p, {{"w", torch::ones({3})}}, {{"fixture", "x"}});
  TensorFile f = load_safetensors(p);
  EXPECT_TRUE(torch::equal(f.at("w"), torch::ones({3})));
  EXPECT_THROW(load_safetensors(d + "/missing.safetensors"), Error);
  EXPECT_FALSE(std::filesystem::exists(p + ".tmp." + std::to_string(::getpid())));
}

TEST(Safetensors, MappedLoadViewsTheFileAndGivesPagesBack) {
  std::string d = test::temp_dir("st_map");
  std::string p = d + "/m.safetensors";
  // A big float tensor (whole pages inside it), an odd-sized half tensor that leaves the next one
  // misaligned for its dtype (copied, not viewed), and the others.
  std::map<std::string, torch::Tensor> t{{"a_big", torch::randn({300, 900})},
                                         {"b_half", torch::randn({3}).to(torch::kFloat16)},
                                         {"c_after", torch::randn({5})},
                                         {"d_int", torch::arange(7, torch::kInt64)},
                                         {"e_empty", torch::zeros({0, 2})}};
  save_safetensors(p, t, {{"k", "v"}}, /*digest=*/true);
  TensorFile f = map_safetensors(p);
  ASSERT_TRUE(f.mapping);
  EXPECT_EQ(f.metadata.at("k"), "v");
  const auto base = reinterpret_cast<uintptr_t>(f.mapping.get());
  auto in_mapping = [&](const torch::Tensor& x) {
    const auto q = reinterpret_cast<uintptr_t>(x.data_ptr());
    return q >= base && q < base + f.mapping_size;
  };
  EXPECT_TRUE(in_mapping(f.at("a_big")));      // viewed
  EXPECT_FALSE(in_mapping(f.at("c_after")));   // data offset 1 080 006: not a multiple of 4, copied
  for (auto& [k, v] : t) {
    EXPECT_TRUE(torch::equal(f.at(k), v)) << k;
    f.release(f.at(k));  // the pages go; reading maps the file again
    EXPECT_TRUE(torch::equal(f.at(k), v)) << k << " after release";
  }
  // Writes stay private (copy-on-write): the file is unchanged.
  f.at("a_big").fill_(1.f);
  EXPECT_TRUE(torch::equal(load_safetensors(p).at("a_big"), t["a_big"]));
  // A view outlives the TensorFile.
  torch::Tensor keep = f.at("a_big");
  f = TensorFile();
  EXPECT_EQ(keep.sum().item<double>(), 300.0 * 900.0);
  // The same errors as load_safetensors: missing, a directory, damaged data (digest).
  EXPECT_THROW(map_safetensors(d + "/missing.safetensors"), Error);
  EXPECT_THROW(map_safetensors(d), Error);
  {
    std::fstream io(p, std::ios::in | std::ios::out | std::ios::binary);
    io.seekp(-3, std::ios::end);
    io.put('\x55');
  }
  EXPECT_THROW(map_safetensors(p), Error);
}

TEST(Npy, RoundTrip) {
  for (auto t : {torch::randn({3, 43, 3}), torch::arange(7, torch::kInt64), torch::randn({2}, torch::kFloat64)}) {
    torch::Tensor r = parse_npy(serialize_npy(t), "mem");
    EXPECT_TRUE(torch::equal(r, t));
  }
  EXPECT_THROW(parse_npy("garbage", "x.npy"), Error);
  std::string good = serialize_npy(torch::randn({4, 4}));
  EXPECT_THROW(parse_npy(good.substr(0, good.size() - 3), "x.npy"), Error);
}

TEST(Npy, ReadsSharedPoses) {
  HA2G_REQUIRE_SHARED("data/poses/ted_expressive_expose_2frames.ted43.npy");
  torch::Tensor p = load_npy(test::shared_dir() + "/data/poses/ted_expressive_expose_2frames.ted43.npy");
  EXPECT_EQ(p.dim(), 3);
  EXPECT_EQ(p.size(1), 43);
  EXPECT_EQ(p.size(2), 3);
}
