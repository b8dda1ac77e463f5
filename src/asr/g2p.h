// Pronunciations for words the dictionary lacks: espeak-ng's IPA phonemes mapped onto the ARPAbet
// phone set of the pocketsphinx en-us acoustic model.
#pragma once
#include <string>
#include <vector>

namespace ha2g::asr {

// IPA phonemes (one per element, stress marks allowed, e.g. {"h", "ə", "l", "ˈoʊ"}) → ARPAbet phones
// ("HH AH L OW"). Phonemes with no English counterpart are decomposed into known ones where possible;
// returns "" when nothing usable remains.
std::string ipa_to_arpabet(const std::vector<std::string>& ipa);

// espeak-ng (voice en-us) pronunciation of `word` (any token: names, numbers, "ha2g") in ARPAbet;
// "" when espeak-ng is unavailable or gives nothing mappable.
std::string g2p_arpabet(const std::string& word);

}  // namespace ha2g::asr
