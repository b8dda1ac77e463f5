// The audio front-end in one include: streaming input, wav I/O, resampling, librosa-compatible mel/dB/onset features.
#pragma once
#include "audio/features.h"
#include "audio/resample.h"
#include "audio/stream.h"
#include "audio/wav.h"
