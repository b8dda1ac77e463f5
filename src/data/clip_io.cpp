// Adapters from the dataset builder to the audio and text front-ends (see clip_io.h).
#include "data/clip_io.h"

#include "audio/features.h"
#include "audio/wav.h"
#include "common/error.h"
#include "text/words.h"

namespace ha2g::data {

std::vector<float> load_clip_audio(const std::string& path, int sample_rate, Resampler r, bool float16) {
  std::vector<float> mono = load_audio_16k(path, r, sample_rate);  // streamed: never the native samples in memory
  require(!mono.empty(), path, "no audio samples");
  if (float16)
    for (float& v : mono) v = round_to_half(v);
  return mono;
}

torch::Tensor clip_log_mel(const std::vector<float>& audio, int sample_rate, int64_t n_mels) {
  MelOptions o;
  o.sample_rate = sample_rate;
  o.n_mels = int(n_mels);
  o.float16_output = true;
  return log_mel_db(audio, o).to(torch::kFloat16).contiguous();
}

std::string normalize_word(const std::string& w) { return ha2g::normalize_word(w); }

std::vector<WindowRecord::Word> load_words_file(const std::string& path) {
  std::vector<WindowRecord::Word> out;
  for (const auto& w : load_words(path)) out.push_back({w.word, w.start, w.end});
  return out;
}

}  // namespace ha2g::data
