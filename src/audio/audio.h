// The audio front-end in one include: wav I/O, resampling, librosa-compatible mel/dB/onset features.
#pragma once
#include "audio/features.h"
#include "audio/resample.h"
#include "audio/wav.h"
