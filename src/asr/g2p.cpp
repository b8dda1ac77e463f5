// IPA → ARPAbet for the en-us acoustic model (see g2p.h).
#include "asr/g2p.h"

#include <array>
#include <string_view>

#include "common/error.h"
#include "text/tts.h"

namespace ha2g::asr {
namespace {

struct PhoneMap {
  std::string_view ipa, arpabet;
};

// espeak-ng's en-us phonemes (and the IPA symbols of other English voices) in ARPAbet. Longest IPA
// symbols first: a phoneme is matched greedily from its start.
constexpr std::array kMap{
    PhoneMap{"aɪə", "AY ER"}, PhoneMap{"aɪɚ", "AY ER"}, PhoneMap{"aʊɚ", "AW ER"}, PhoneMap{"aʊə", "AW ER"},
    PhoneMap{"ɑːɹ", "AA R"},  PhoneMap{"ɔːɹ", "AO R"},  PhoneMap{"oːɹ", "AO R"},  PhoneMap{"ɛəɹ", "EH R"},
    PhoneMap{"ɪəɹ", "IH R"},  PhoneMap{"ʊəɹ", "UH R"},  PhoneMap{"ɜːɹ", "ER"},    PhoneMap{"aɪ", "AY"},
    PhoneMap{"aʊ", "AW"},     PhoneMap{"eɪ", "EY"},     PhoneMap{"oʊ", "OW"},     PhoneMap{"əʊ", "OW"},
    PhoneMap{"ɔɪ", "OY"},     PhoneMap{"ɑː", "AA"},     PhoneMap{"ɔː", "AO"},     PhoneMap{"ɜː", "ER"},
    PhoneMap{"iː", "IY"},     PhoneMap{"uː", "UW"},     PhoneMap{"oː", "OW"},     PhoneMap{"eː", "EY"},
    PhoneMap{"ʊɹ", "UH R"},   PhoneMap{"ɛɹ", "EH R"},   PhoneMap{"ɪɹ", "IH R"},   PhoneMap{"ɑɹ", "AA R"},
    PhoneMap{"ɔɹ", "AO R"},   PhoneMap{"ɛə", "EH R"},   PhoneMap{"ɪə", "IH R"},   PhoneMap{"ʊə", "UH R"},
    PhoneMap{"tʃ", "CH"},     PhoneMap{"dʒ", "JH"},     PhoneMap{"l̩", "AH L"},    PhoneMap{"n̩", "AH N"},
    PhoneMap{"m̩", "AH M"},    PhoneMap{"ɚ", "ER"},      PhoneMap{"ɝ", "ER"},      PhoneMap{"ɜ", "ER"},
    PhoneMap{"ɑ", "AA"},      PhoneMap{"ɒ", "AA"},      PhoneMap{"æ", "AE"},      PhoneMap{"a", "AE"},
    PhoneMap{"ʌ", "AH"},      PhoneMap{"ə", "AH"},      PhoneMap{"ɐ", "AH"},      PhoneMap{"ɔ", "AO"},
    PhoneMap{"ɛ", "EH"},      PhoneMap{"e", "EH"},      PhoneMap{"ɪ", "IH"},      PhoneMap{"ᵻ", "IH"},
    PhoneMap{"ɨ", "IH"},      PhoneMap{"i", "IY"},      PhoneMap{"ʊ", "UH"},      PhoneMap{"u", "UW"},
    PhoneMap{"o", "OW"},      PhoneMap{"y", "UW"},      PhoneMap{"ø", "ER"},      PhoneMap{"œ", "ER"},
    PhoneMap{"b", "B"},       PhoneMap{"d", "D"},       PhoneMap{"ð", "DH"},      PhoneMap{"f", "F"},
    PhoneMap{"ɡ", "G"},       PhoneMap{"g", "G"},       PhoneMap{"h", "HH"},      PhoneMap{"k", "K"},
    PhoneMap{"l", "L"},       PhoneMap{"ɫ", "L"},       PhoneMap{"m", "M"},       PhoneMap{"n", "N"},
    PhoneMap{"ŋ", "NG"},      PhoneMap{"p", "P"},       PhoneMap{"ɹ", "R"},       PhoneMap{"r", "R"},
    PhoneMap{"ɾ", "T"},       PhoneMap{"ʔ", "T"},       PhoneMap{"s", "S"},       PhoneMap{"ʃ", "SH"},
    PhoneMap{"t", "T"},       PhoneMap{"θ", "TH"},      PhoneMap{"v", "V"},       PhoneMap{"w", "W"},
    PhoneMap{"ʍ", "W"},       PhoneMap{"j", "Y"},       PhoneMap{"z", "Z"},       PhoneMap{"ʒ", "ZH"},
    PhoneMap{"x", "K"},       PhoneMap{"ç", "HH"},      PhoneMap{"ɬ", "L"},       PhoneMap{"β", "V"},
};

}  // namespace

std::string ipa_to_arpabet(const std::vector<std::string>& ipa) {
  std::string out;
  for (const std::string& raw : ipa) {
    // Stress marks precede the vowel: drop them so that "ˈoʊ" matches "oʊ" (length marks stay: "iː").
    std::string p = raw;
    for (std::string_view m : {std::string_view("ˈ"), std::string_view("ˌ")})
      for (size_t q; (q = p.find(m)) != std::string::npos;) p.erase(q, m.size());
    size_t i = 0;
    while (i < p.size()) {
      const PhoneMap* hit = nullptr;
      for (const PhoneMap& m : kMap)
        if (p.compare(i, m.ipa.size(), m.ipa) == 0) {
          hit = &m;
          break;
        }
      if (hit) {
        if (!out.empty()) out += ' ';
        out += hit->arpabet;
        i += hit->ipa.size();
        continue;
      }
      // No phone of its own (length, syllabic and other diacritics, unknown symbols): skip one UTF-8 character.
      ++i;
      while (i < p.size() && (static_cast<unsigned char>(p[i]) & 0xC0) == 0x80) ++i;
    }
  }
  return out;
}

std::string g2p_arpabet(const std::string& word) {
  try {
    std::string phones;
    for (const std::vector<std::string>& w : phonemize(word, "en-us")) {
      const std::string a = ipa_to_arpabet(w);
      if (!a.empty()) phones += (phones.empty() ? "" : " ") + a;
    }
    return phones;
  } catch (const Error&) {
    return "";  // espeak-ng missing: the caller treats the word as unpronounceable
  }
}

}  // namespace ha2g::asr
