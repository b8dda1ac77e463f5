// librosa-compatible spectral features: STFT power, Slaney mel filter bank, log-mel dB (HA2G's audio input),
// onset strength and onset detection (BC's audio beats). Defaults reproduce librosa 0.8.1; 0.9.2 is a switch.
#pragma once
#include <torch/torch.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

namespace ha2g {

enum class PadMode { kReflect, kZeros };  // librosa 0.8.x centres with 'reflect', 0.9.x with zeros

struct MelOptions {
  int sample_rate = 16000;
  int n_fft = 1024;
  int hop_length = 512;
  int n_mels = 128;
  double fmin = 0.0;
  double fmax = -1.0;                  // < 0: sample_rate / 2
  PadMode pad = PadMode::kReflect;     // 0.8.1 (published data); kZeros = librosa 0.9.x
  double amin = 1e-10;
  double top_db = 80.0;                // < 0: no floor
  bool float16_audio = false;          // the published dataset builder cast the audio to float16 first
  bool float16_output = false;         // round the dB values to float16 (as the dataset stores them)
};

struct OnsetOptions {
  int sample_rate = 16000;
  int hop_length = 512;
  int n_fft = 2048;
  int n_mels = 128;
  double fmax = 11025.0;               // librosa 0.8.1's fixed default; 0.9.x uses sample_rate / 2 (< 0)
  PadMode pad = PadMode::kReflect;
  double delta = 0.07;                 // peak-pick threshold above the local mean
  // librosa 0.9.2 behaviour: zero padding and fmax = sr / 2.
  static OnsetOptions librosa_0_9_2() {
    OnsetOptions o;
    o.fmax = -1.0;
    o.pad = PadMode::kZeros;
    return o;
  }
};

// --- tables (all as librosa/scipy compute them) ---
std::vector<double> hann_window_periodic(int n);                       // scipy get_window('hann', n, fftbins=True)
std::vector<double> fft_frequencies(int sample_rate, int n_fft);       // linspace(0, sr/2, 1 + n_fft/2)
std::vector<double> mel_frequencies(int n, double fmin, double fmax);  // Slaney scale, linspace in mel
double hz_to_mel(double hz);                                            // Slaney
double mel_to_hz(double mel);
// (n_mels, 1 + n_fft/2) Slaney-normalised basis; float32 with librosa's two roundings, or pure double.
torch::Tensor mel_basis(int sample_rate, int n_fft, int n_mels, double fmin = 0.0, double fmax = -1.0,
                        bool float64 = false);

// --- spectrogram path ---
// |STFT|² as librosa computes it for float32 input: (1 + n_fft/2, T) float32, T = 1 + n / hop.
torch::Tensor stft_power(const float* x, int64_t n, int n_fft, int hop_length, PadMode pad);
// Mel power spectrogram (n_mels, T) float32, accumulated sequentially in float32 like the reference BLAS.
torch::Tensor mel_power(const float* x, int64_t n, const MelOptions& o = {});
// librosa.power_to_db in float32. ref < 0 means ref = max(S) over the whole input (np.max).
torch::Tensor power_to_db(const torch::Tensor& S, double ref = -1.0, double amin = 1e-10, double top_db = 80.0);
// HA2G's input feature: power_to_db(mel_power, ref=max) — (n_mels, T) float32 (float16-rounded on request).
torch::Tensor log_mel_db(const float* x, int64_t n, const MelOptions& o = {});
inline torch::Tensor log_mel_db(const std::vector<float>& x, const MelOptions& o = {}) {
  return log_mel_db(x.data(), int64_t(x.size()), o);
}

// librosa-compatible log-mel dB of the whole input, HA2G's input feature of a whole recording: (n_mels, 1 + n/hop) float32 with
// ref = max over the whole input, floor max − top_db and (o.float16_output) float16 rounding. Identical to
// log_mel_db() but computed `block_frames` frames at a time, so an hour of audio needs no STFT of the
// whole signal in memory.
torch::Tensor log_mel_db_blockwise(const float* x, int64_t n, const MelOptions& o, int64_t block_frames = 2048);

// A source of mono samples at the features' rate: fills up to `max` samples of `dst`, returns how many;
// 0 at the end (e.g. AudioReader::read).
using SampleSource = std::function<int64_t(float* dst, int64_t max)>;
// The n samples at x as a SampleSource (x must outlive it).
SampleSource samples_from_memory(const float* x, int64_t n);
// log_mel_db_blockwise() of everything `read` delivers, bit for bit, holding one block of samples at a
// time instead of the whole signal (LogMelSpool in memory, then all()). With o.float16_output the result
// is kHalf (the same values in half the memory: 29 MB per hour at the defaults); otherwise float32. *n_samples (optional)
// receives how many samples were read. Error when the source delivers nothing.
torch::Tensor log_mel_db_stream(const SampleSource& read, const MelOptions& o, int64_t* n_samples = nullptr,
                                int64_t block_frames = 2048);

// log_mel_db_stream's spectrogram without holding it: one pass over `read` computes every frame's log power
// (float32) into a spool — a ScratchFile (common/atomic_file.h) by default, memory with Storage::kMemory
// or when no scratch file can be made — and the input-wide parts of power_to_db (the reference = the
// input's maximum, the floor max − top_db) and the float16 rounding are applied when frames are read
// back. frames()/all() are bit for bit log_mel_db_stream's values. An hour at the defaults spools 57 MB
// to disk and keeps ~nothing in memory, so generation from a stream stays bounded by the chunk.
class LogMelSpool {
 public:
  enum class Storage { kScratchFile, kMemory };
  LogMelSpool(const SampleSource& read, const MelOptions& o, int64_t block_frames = 2048,
              Storage where = Storage::kScratchFile);
  ~LogMelSpool();
  LogMelSpool(const LogMelSpool&) = delete;
  LogMelSpool& operator=(const LogMelSpool&) = delete;

  int64_t n_samples() const { return n_samples_; }
  int64_t n_frames() const { return n_frames_; }
  int64_t n_mels() const { return n_mels_; }
  bool on_disk() const;
  // Frames [f0, f0 + n): (n_mels, n) float32, the final values (float16-rounded with o.float16_output).
  torch::Tensor frames(int64_t f0, int64_t n) const;
  // The smallest value of the whole spectrogram (the floor: what silence maps to).
  float min_value() const;
  // The whole spectrogram as log_mel_db_stream returns it: kHalf with o.float16_output, else kFloat32.
  torch::Tensor all() const;

 private:
  struct Store;
  float finish_value(float l1) const;
  void read_log_power(int64_t f0, int64_t n, float* dst) const;  // frame-major (n, n_mels)
  std::unique_ptr<Store> store_;
  int64_t n_samples_ = 0, n_frames_ = 0, n_mels_ = 0;
  bool half_ = false, has_floor_ = false;
  float ref_db_ = 0, floor_ = 0, min_l1_ = 0;
};

// Spectrogram frames the published code expects for n motion frames at `fps`:
// round((n/fps·sample_rate − n_fft)/hop + 1) with Python's round half to even (34 → 70, 42 → 86).
int64_t spectrogram_length_from_motion_length(int64_t n_frames, double fps = 15.0, const MelOptions& o = {});

// --- onsets ---
// librosa.onset.onset_strength(y, sr) (T,) float32.
torch::Tensor onset_strength(const float* x, int64_t n, const OnsetOptions& o = {});
// librosa.onset.onset_detect on a given envelope (normalised to [0, 1] first, then peak picking).
std::vector<int64_t> onset_frames_from_envelope(const torch::Tensor& env, const OnsetOptions& o = {});
std::vector<int64_t> onset_frames(const float* x, int64_t n, const OnsetOptions& o = {});
// units='time': frame · hop / sr in seconds.
std::vector<double> onset_times(const float* x, int64_t n, const OnsetOptions& o = {});
std::vector<double> frames_to_time(const std::vector<int64_t>& frames, int sample_rate, int hop_length);

// Rounds to float16 and back (IEEE round-to-nearest-even), as numpy's astype(float16).
float round_to_half(float v);

}  // namespace ha2g
