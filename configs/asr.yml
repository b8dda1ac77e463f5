# Speech recognition and forced alignment settings (ha2g transcribe / generate / dataset build --asr-config).
# These are the defaults; a file needs only the keys it changes. docs/asr.md explains them.
model_dir: ""                   # pocketsphinx model folder (en-us/, en-us.lm.bin, cmudict-en-us.dict); empty = $HA2G_ASR_MODEL or  /usr/share/pocketsphinx/model/en-us
hmm: ""                         # acoustic model folder; empty = <model_dir>/en-us
lm: ""                          # n-gram language model (.lm.bin / ARPA); empty = <model_dir>/en-us.lm.bin
dict: ""                        # pronunciation dictionary; empty = <model_dir>/cmudict-en-us.dict
beam: 1e-48                     # Viterbi beam (smaller = wider, slower)
wbeam: 7e-29                    # word-exit beam
maxhmmpf: 30000                 # most active HMMs per frame (-1 = no limit)
lw: 6.5                         # language-model weight
wip: 0.65                       # word insertion penalty
fwdflat: true                   # second (flat-lexicon) search pass: slower, slightly more accurate
threads: 0                      # decoders run in parallel over speech chunks (0 = all cores, at most 4)
vad_threshold_db: 12.0          # speech = frame energy above the noise floor by this many dB
vad_floor_dbfs: -60.0           # frames quieter than this (dB full scale) are never speech
min_speech_s: 0.1               # shorter bursts of energy are not speech
min_pause_s: 0.3                # shorter pauses do not split speech
pad_s: 0.25                     # silence kept around each speech region
max_chunk_s: 20.0               # longest stretch decoded at once (bounds memory; cut at the quietest frame)
min_confidence: 0.0             # recognized words with a lower posterior are dropped (0 = keep all)
warn_confidence: 0.35           # warn when the mean word posterior of a recognition is lower
align_segment_s: 15.0           # alignment: target length of the pieces aligned at once, cut where recognizer and transcript agree
align_max_segment_s: 120.0      # alignment: longer stretches without agreement are split evenly (bounds memory and time)
skip_prob: 1e-20                # alignment: probability of skipping a transcript word (unspoken words)
max_words_per_second: 8.0       # transcripts denser than this for the audio are refused
warn_match: 0.3                 # warn when fewer of the transcript's words were recognized or placed
g2p: true                       # pronounce words missing from the dictionary with espeak-ng (else: not placed)
max_audio_s: 14400              # longer audio is refused
