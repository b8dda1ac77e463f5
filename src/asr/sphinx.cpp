// pocketsphinx decoder wrapper (see sphinx.h). All pocketsphinx/sphinxbase calls of the project live here.
#include "asr/sphinx.h"

#include <pocketsphinx.h>
#include <sphinxbase/ckd_alloc.h>
#include <sphinxbase/err.h>
#include <sphinxbase/fsg_model.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <mutex>

#include "common/error.h"

namespace ha2g::asr {
namespace {

// sphinxbase logs every step to stderr through one global stream; the CLI stays quiet unless
// $HA2G_ASR_LOG is set (then the log goes to stderr, useful when a model fails to load).
void configure_logging_once() {
  static std::once_flag once;
  std::call_once(once, [] {
    const char* v = std::getenv("HA2G_ASR_LOG");
    err_set_logfp(v && *v && std::string(v) != "0" ? stderr : nullptr);
  });
}

std::string fmt_double(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

bool is_filler_word(const char* w) { return w[0] == '<' || w[0] == '['; }

// "to(2)" → "to".
std::string base_word(const char* w) {
  std::string s = w;
  const size_t p = s.rfind('(');
  if (p != std::string::npos && p > 0 && s.back() == ')') s.erase(p);
  return s;
}

}  // namespace

struct SphinxDecoder::Impl {
  cmd_ln_t* config = nullptr;
  ps_decoder_t* ps = nullptr;
  bool has_lm = false;
  int frame_rate = 100;
  ~Impl() {
    if (ps) ps_free(ps);
    if (config) cmd_ln_free_r(config);
  }

  std::vector<SphinxSegment> segments(bool with_posterior) {
    std::vector<SphinxSegment> out;
    logmath_t* lmath = ps_get_logmath(ps);
    for (ps_seg_t* it = ps_seg_iter(ps); it; it = ps_seg_next(it)) {
      SphinxSegment s;
      const char* w = ps_seg_word(it);
      if (!w) continue;
      ps_seg_frames(it, &s.start_frame, &s.end_frame);
      s.filler = is_filler_word(w);
      s.word = s.filler ? std::string(w) : base_word(w);
      if (with_posterior) {
        int32 ascr = 0, lscr = 0, lback = 0;
        const int32 post = ps_seg_prob(it, &ascr, &lscr, &lback);
        s.posterior = std::clamp(logmath_exp(lmath, post), 0.0, 1.0);
      }
      out.push_back(std::move(s));
    }
    return out;
  }

  void decode(const int16_t* pcm, size_t n, const char* what) {
    require(ps_start_utt(ps) >= 0, "asr", std::string("pocketsphinx could not start the ") + what);
    // full_utt = TRUE: the whole chunk at once, so cepstral mean normalisation uses all of it.
    const int r = ps_process_raw(ps, pcm, n, FALSE, TRUE);
    ps_end_utt(ps);
    require(r >= 0, "asr", std::string("pocketsphinx failed to decode the ") + what);
  }
};

SphinxDecoder::SphinxDecoder(const AsrOptions& o, bool with_lm) : impl_(std::make_unique<Impl>()) {
  configure_logging_once();
  o.validate();
  const std::string hmm = o.hmm_path(), dict = o.dict_path();
  const std::string lm = with_lm ? o.lm_path() : std::string();
  std::vector<std::string> args = {"-hmm", hmm, "-dict", dict,
                                   // Our own segmentation decides what is decoded; pocketsphinx's VAD would
                                   // drop frames and shift the word times.
                                   "-remove_silence", "no", "-beam", fmt_double(o.beam), "-wbeam",
                                   fmt_double(o.wbeam), "-maxhmmpf", std::to_string(o.maxhmmpf), "-lw",
                                   fmt_double(o.lw), "-wip", fmt_double(o.wip)};
  if (with_lm) {
    args.insert(args.end(), {"-lm", lm, "-fwdflat", o.fwdflat ? "yes" : "no", "-bestpath", "yes"});
  } else {
    // Alignment reads the Viterbi backtrace; the FSG lattice pass is quadratic in the history size.
    args.insert(args.end(), {"-bestpath", "no"});
  }
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  impl_->config = cmd_ln_parse_r(nullptr, ps_args(), int32(argv.size()), argv.data(), FALSE);
  require(impl_->config != nullptr, "asr", "pocketsphinx rejected its settings");
  impl_->ps = ps_init(impl_->config);
  require(impl_->ps != nullptr, hmm,
          "pocketsphinx could not load the model (" + hmm + ", " + dict + (with_lm ? ", " + lm : "") +
              "); set HA2G_ASR_LOG=1 to see its log");
  impl_->has_lm = with_lm;
  impl_->frame_rate = int(cmd_ln_int32_r(impl_->config, "-frate"));
}

SphinxDecoder::~SphinxDecoder() = default;

std::vector<std::string> SphinxDecoder::pronunciations(const std::string& word) const {
  std::vector<std::string> out;
  for (int k = 1; k <= 32; ++k) {
    const std::string key = k == 1 ? word : word + "(" + std::to_string(k) + ")";
    char* p = ps_lookup_word(impl_->ps, key.c_str());
    if (!p) {
      if (k > 1) break;
      continue;  // no base entry: the word is unknown
    }
    out.emplace_back(p);
    ckd_free(p);
  }
  return out;
}

bool SphinxDecoder::add_word(const std::string& word, const std::string& phones) {
  return ps_add_word(impl_->ps, word.c_str(), phones.c_str(), FALSE) >= 0;
}

std::vector<SphinxSegment> SphinxDecoder::recognize(const int16_t* pcm, size_t n) {
  require(impl_->has_lm, "asr", "this decoder was started without a language model");
  impl_->decode(pcm, n, "recognition");
  return impl_->segments(true);
}

std::vector<SphinxSegment> SphinxDecoder::align(const int16_t* pcm, size_t n, const std::vector<std::string>& labels,
                                                double skip_prob, bool may_end_early) {
  if (labels.empty()) return {};
  ps_decoder_t* ps = impl_->ps;
  logmath_t* lmath = ps_get_logmath(ps);
  const int32 K = int32(labels.size());
  fsg_model_t* fsg = fsg_model_init("align", lmath, 1.0f, K + 1);
  fsg->start_state = 0;
  fsg->final_state = K;
  const int32 skip_logp = logmath_log(lmath, skip_prob);
  for (int32 j = 0; j < K; ++j) {
    const int wid = fsg_model_word_add(fsg, labels[size_t(j)].c_str());
    fsg_model_trans_add(fsg, j, j + 1, 0, wid);
    fsg_model_null_trans_add(fsg, j, j + 1, skip_logp);
    if (may_end_early) fsg_model_null_trans_add(fsg, j, K, 0);
  }
  // fsg_search follows one null arc per word exit: it needs the transitive closure.
  glist_free(fsg_model_null_trans_closure(fsg, nullptr));
  const int set = ps_set_fsg(ps, "align", fsg);
  fsg_model_free(fsg);  // the search keeps its own reference
  require(set >= 0 && ps_set_search(ps, "align") >= 0, "asr", "pocketsphinx rejected the alignment grammar");
  impl_->decode(pcm, n, "alignment");
  std::vector<SphinxSegment> segs = impl_->segments(false);
  return segs;
}

std::vector<int16_t> to_pcm16(const float* x, int64_t n) {
  std::vector<int16_t> out(size_t(std::max<int64_t>(0, n)));
  for (int64_t i = 0; i < n; ++i) {
    const float v = std::isfinite(x[i]) ? std::clamp(x[i], -1.0f, 1.0f) : 0.0f;
    out[size_t(i)] = int16_t(std::lround(v * 32767.0f));
  }
  return out;
}

}  // namespace ha2g::asr
