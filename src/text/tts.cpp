// espeak-ng wrapper: synchronous synthesis into memory with word events, then resampling to 16 kHz.
#include "text/tts.h"

#include <espeak-ng/speak_lib.h>

#include <algorithm>
#include <cmath>
#include <mutex>

#include "audio/resample.h"
#include "common/error.h"

namespace ha2g {
namespace {

std::mutex g_espeak_mutex;  // espeak-ng keeps global state: one synthesis at a time
int g_espeak_rate = 0;      // its output rate once initialised (22050), −1 after a failed init

struct WordEvent {
  int text_position, length, audio_ms;
};

struct SynthContext {
  std::vector<short> pcm;
  std::vector<WordEvent> words;
};

int synth_callback(short* wav, int numsamples, espeak_EVENT* events) {
  SynthContext* ctx = nullptr;
  for (espeak_EVENT* e = events; e && e->type != espeakEVENT_LIST_TERMINATED; ++e) {
    ctx = static_cast<SynthContext*>(e->user_data);
    if (ctx && e->type == espeakEVENT_WORD) ctx->words.push_back({e->text_position, e->length, e->audio_position});
  }
  if (!ctx && events) ctx = static_cast<SynthContext*>(events->user_data);
  if (ctx && wav && numsamples > 0) ctx->pcm.insert(ctx->pcm.end(), wav, wav + numsamples);
  return 0;  // continue
}

std::string espeak_error(espeak_ERROR e) {
  switch (e) {
    case EE_OK: return "ok";
    case EE_BUFFER_FULL: return "buffer full";
    case EE_NOT_FOUND: return "not found";
    default: return "internal error";
  }
}

bool starts_word(unsigned char c) { return c >= 0x80 || std::isalnum(c); }
bool is_word_char(unsigned char c) { return starts_word(c) || c == '\'' || c == '-'; }

// Caller holds g_espeak_mutex. Initialises espeak-ng once; Error when it cannot.
int espeak_ready(const std::string& where) {
  if (g_espeak_rate == 0) {
    int r = espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, nullptr, espeakINITIALIZE_DONT_EXIT);
    g_espeak_rate = r > 0 ? r : -1;
  }
  require(g_espeak_rate > 0, where, "espeak-ng could not be initialised (is espeak-ng-data installed?)");
  return g_espeak_rate;
}

}  // namespace

std::vector<std::vector<std::string>> phonemize(const std::string& text, const std::string& voice) {
  const std::string where = "espeak-ng";
  require(text.size() <= (size_t(1) << 16), where, "text to phonemize too long (over 64 kB)");
  std::string ipa;
  {
    std::lock_guard<std::mutex> lock(g_espeak_mutex);
    espeak_ready(where);
    espeak_ERROR e = espeak_SetVoiceByName(voice.c_str());
    require(e == EE_OK, where, "espeak-ng voice '" + voice + "': " + espeak_error(e));
    const void* p = text.c_str();
    // Mode: IPA (bit 1), phonemes separated by '_' (bits 8-23); one call per clause.
    const int mode = 0x02 | (int('_') << 8);
    for (int guard = 0; p && guard < 100000; ++guard) {
      const char* r = espeak_TextToPhonemes(&p, espeakCHARS_UTF8, mode);
      if (r) ipa += std::string(r) + " ";
    }
  }
  std::vector<std::vector<std::string>> out;
  std::vector<std::string> word;
  std::string ph;
  auto end_phoneme = [&] {
    if (!ph.empty()) word.push_back(ph);
    ph.clear();
  };
  for (char c : ipa) {
    if (c == '_') {
      end_phoneme();
    } else if (c == ' ' || c == '\n' || c == '\t') {
      end_phoneme();
      if (!word.empty()) out.push_back(word);
      word.clear();
    } else {
      ph += c;
    }
  }
  return out;
}

Speech speak(const std::string& text, const SpeechOptions& o, int sample_rate) {
  const std::string where = "tts";
  require(!text.empty() && text.find_first_not_of(" \t\r\n") != std::string::npos, where, "empty text");
  require(text.size() <= (size_t(1) << 20), where, "text too long (over 1 MB)");
  require(o.rate_wpm >= 80 && o.rate_wpm <= 450, where, "rate_wpm must be in [80, 450]");
  require(o.pitch >= 0 && o.pitch <= 100 && o.pitch_range >= 0 && o.pitch_range <= 100, where,
          "pitch and pitch_range must be in [0, 100]");
  require(std::isfinite(o.word_gap_s) && o.word_gap_s >= 0 && o.word_gap_s <= 10, where, "word_gap_s must be in [0, 10]");
  require(sample_rate > 0 && sample_rate <= 192000, where, "invalid sample rate");

  SynthContext ctx;
  int native_rate = 0;
  {
    std::lock_guard<std::mutex> lock(g_espeak_mutex);
    native_rate = espeak_ready(where);
    espeak_SetSynthCallback(synth_callback);
    espeak_ERROR e = espeak_SetVoiceByName(o.voice.c_str());
    require(e == EE_OK, where, "espeak-ng voice '" + o.voice + "': " + espeak_error(e));
    espeak_SetParameter(espeakRATE, o.rate_wpm, 0);
    espeak_SetParameter(espeakPITCH, o.pitch, 0);
    espeak_SetParameter(espeakRANGE, o.pitch_range, 0);
    espeak_SetParameter(espeakWORDGAP, int(std::lround(o.word_gap_s * 100.0)), 0);
    e = espeak_Synth(text.c_str(), text.size() + 1, 0, POS_CHARACTER, 0, espeakCHARS_UTF8, nullptr, &ctx);
    require(e == EE_OK, where, "espeak-ng synthesis failed: " + espeak_error(e));
    espeak_Synchronize();
  }
  require(!ctx.pcm.empty(), where, "espeak-ng produced no audio for the text");

  std::vector<float> native(ctx.pcm.size());
  for (size_t i = 0; i < ctx.pcm.size(); ++i) native[i] = float(ctx.pcm[i]) / 32768.0f;
  Speech sp;
  sp.sample_rate = sample_rate;
  sp.samples = resample(native, native_rate, sample_rate, Resampler::kResampy022);
  const double dur = sp.duration_s();

  // espeak reports text positions in characters (1-based); map them to byte offsets of the UTF-8 text.
  std::vector<size_t> char_to_byte;
  for (size_t i = 0; i < text.size(); ++i)
    if ((static_cast<unsigned char>(text[i]) & 0xC0) != 0x80) char_to_byte.push_back(i);
  char_to_byte.push_back(text.size());
  // End of voiced audio: last sample above 1% of the peak.
  float peak = 0.0f;
  for (float v : sp.samples) peak = std::max(peak, std::fabs(v));
  size_t last_voiced = sp.samples.size();
  while (last_voiced > 0 && std::fabs(sp.samples[last_voiced - 1]) <= 0.01f * peak) --last_voiced;
  const double voiced_end = double(last_voiced) / sample_rate;

  // Each word is the whole token of the input text at the event's position (espeak's own length stops
  // at apostrophes: "It's" → "It"). Events inside the previous token (a number spoken as several words,
  // "2026" → "two thousand twenty six") are dropped.
  size_t prev_end = 0;
  for (const WordEvent& ev : ctx.words) {
    const int64_t c0 = int64_t(ev.text_position) - 1;
    if (c0 < 0 || c0 >= int64_t(char_to_byte.size()) - 1) continue;
    size_t b0 = char_to_byte[size_t(c0)];
    if (b0 < prev_end) continue;
    while (b0 < text.size() && !starts_word(static_cast<unsigned char>(text[b0]))) ++b0;
    size_t b1 = b0;
    while (b1 < text.size() && is_word_char(static_cast<unsigned char>(text[b1]))) ++b1;
    while (b1 > b0 && (text[b1 - 1] == '\'' || text[b1 - 1] == '-')) --b1;
    if (b0 >= b1) continue;
    prev_end = b1;
    Word w;
    w.word = text.substr(b0, b1 - b0);
    w.start = std::clamp(ev.audio_ms / 1000.0, 0.0, dur);
    if (!sp.words.empty() && w.start < sp.words.back().start) w.start = sp.words.back().start;
    sp.words.push_back(std::move(w));
  }
  for (size_t i = 0; i < sp.words.size(); ++i) {
    double end = i + 1 < sp.words.size() ? sp.words[i + 1].start : std::max(voiced_end, sp.words[i].start);
    sp.words[i].end = std::clamp(end, sp.words[i].start, dur);
  }
  return sp;
}

}  // namespace ha2g
