// The participant's page of a user study: one self-contained HTML file (no network, no external script
// or style) that shows the instructions of the seed's §10, every clip's blinded side-by-side video and the
// three 1–5 ratings per position, keeps the answers in the browser while it is open, and downloads them as
// a CSV (columns in answers_csv_header()).
#pragma once
#include <string>

#include "study/design.h"

namespace ha2g::study {

// What the page says. The defaults are the seed's instructions (§10); a study may word them otherwise.
struct StudyText {
  std::string title = "Co-speech gesture study";
  std::string intro =
      "Each video shows several animated upper bodies side by side, labelled A, B, C, ..., all moving to the "
      "same speech. They come from different methods or from real recordings, placed in a random order that "
      "changes from video to video; you are not told which is which. Watch each video (as often as you like, "
      "with the sound on) and rate every figure on the three questions below, from 1 (worst) to 5 (best).";
  std::string question_title[kQuestions] = {"Naturalness", "Smoothness", "Synchrony"};
  std::string question_text[kQuestions] = {
      "Does the motion look natural and like real human poses, regardless of the background speech? There "
      "should not be any strange angles or unnatural movements.",
      "Does the motion keep smooth in time, with no obvious rigid or stuck movements, regardless of the "
      "background speech audio?",
      "Does the motion match the corresponding speech audio, both rhythmically and semantically?"};
  std::string scale = "1 = very poor, 2 = poor, 3 = fair, 4 = good, 5 = very good.";
};

// "study,participant,clip,position,naturalness,smoothness,synchrony"
std::string answers_csv_header();

// The page of participant `p` (index into key.participants). Videos are referenced as "<clip id>.mp4"
// beside the page. The page names no method.
std::string participant_form_html(const StudyKey& key, int64_t p, const StudyText& text = {});

// The study folder's index.html: links to every participant's page (for serving the folder statically).
std::string study_index_html(const StudyKey& key, const StudyText& text = {});

}  // namespace ha2g::study
