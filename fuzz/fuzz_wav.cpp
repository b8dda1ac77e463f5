// libFuzzer target: decoding any byte string as audio must give samples or ha2g::Error, never a crash.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "audio/stream.h"
#include "audio/wav.h"
#include "common/error.h"
#include "seeds.h"

namespace {
std::string le(uint32_t v, int n) {
  std::string s;
  for (int i = 0; i < n; ++i) s += char((v >> (8 * i)) & 0xFF);
  return s;
}
std::string wav(int tag, int ch, int rate, int bits, const std::string& data, bool cb_size) {
  std::string fmt = le(uint32_t(tag), 2) + le(uint32_t(ch), 2) + le(uint32_t(rate), 4) +
                    le(uint32_t(rate * ch * bits / 8), 4) + le(uint32_t(ch * bits / 8), 2) + le(uint32_t(bits), 2);
  if (cb_size) fmt += le(0, 2);
  std::string body = "WAVEfmt " + le(uint32_t(fmt.size()), 4) + fmt + "data" + le(uint32_t(data.size()), 4) + data;
  return "RIFF" + le(uint32_t(body.size()), 4) + body;
}
ha2g::fuzz::Seeds make_seeds() {
  std::string pcm16, pcm24, f32, u8;
  for (int i = 0; i < 64; ++i) {
    pcm16 += le(uint32_t(int16_t(i * 500 - 16000)), 2);
    pcm24 += le(uint32_t(i * 100000 - 3200000), 3);
    float v = float(i) / 64.0f - 0.5f;
    f32 += std::string(reinterpret_cast<const char*>(&v), 4);
    u8 += char(i * 4);
  }
  std::string full = wav(1, 1, 16000, 16, pcm16, false);
  return {{"pcm16_mono.wav", full},
          {"pcm16_stereo_44k.wav", wav(1, 2, 44100, 16, pcm16, true)},
          {"pcm24_stereo.wav", wav(1, 2, 48000, 24, pcm24, false)},
          {"float32_shortfmt.wav", wav(3, 1, 16000, 32, f32, false)},
          {"float32_cbsize.wav", wav(3, 2, 22050, 32, f32, true)},
          {"pcm8.wav", wav(1, 1, 8000, 8, u8, false)},
          {"truncated.wav", full.substr(0, 50)},
          {"header_only.wav", wav(1, 1, 16000, 16, "", false)}};
}
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  ha2g::fuzz::write_seeds_if_asked(make_seeds());
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    ha2g::AudioLimits lim;  // a compressed (FLAC/OGG) input may expand: keep what it can decode small
    lim.max_seconds = 30;
    lim.max_channels = 8;
    lim.max_sample_rate = 192000;
    ha2g::Audio a = ha2g::decode_audio(std::string(reinterpret_cast<const char*>(data), size), "fuzz.wav", lim, 1 << 22);
    if (a.channels > 1) (void)ha2g::downmix_mean(a);
  } catch (const ha2g::Error&) {
  }
  try {  // a window: the start is a seek in the file image, not a decode
    ha2g::AudioLimits lim;
    lim.max_seconds = 30;
    lim.max_channels = 8;
    lim.max_sample_rate = 192000;
    ha2g::NativeReader r(ha2g::open_sndfile_bytes(std::string(reinterpret_cast<const char*>(data), size), "fuzz.wav", lim),
                         lim, ha2g::AudioWindow{0.01, 0.05});
    std::vector<float> buf(4096 * 8);
    while (r.read(buf.data(), 4096) > 0) {
    }
  } catch (const ha2g::Error&) {
  }
  return 0;
}
