// The HTML pages of a user study (see form.h).
#include "study/form.h"

#include "common/error.h"

namespace ha2g::study {
namespace {
std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      case '\'': o += "&#39;"; break;
      default: o += c;
    }
  }
  return o;
}

// JSON as a script literal: no "</" can close the <script> element.
std::string js(const nlohmann::json& j) {
  std::string o;
  for (char c : j.dump()) o += c == '<' ? std::string("\\u003c") : std::string(1, c);
  return o;
}

const char* kStyle = R"(body{font-family:system-ui,sans-serif;max-width:1100px;margin:1em auto;padding:0 1em;color:#222}
h1{font-size:1.5em}h2{font-size:1.2em;margin-top:1.6em}.who{color:#555}
video{width:100%;background:#000;margin:.4em 0}
table.r{border-collapse:collapse;margin:.4em 0}table.r th,table.r td{border:1px solid #ccc;padding:.25em .6em;text-align:center}
table.r td label{margin:0 .15em;cursor:pointer}.clip{border-top:2px solid #ddd;padding-top:.4em}
.missing{background:#fff3cd}#bar{position:sticky;bottom:0;background:#f4f4f4;border-top:1px solid #ccc;padding:.6em}
button{font-size:1em;padding:.4em 1em}
)";

// Keeps the answers in localStorage (a reload or a closed tab loses nothing) and writes the CSV.
const char* kScript = R"(
(function () {
  var store = 'ha2g-study-' + STUDY + '-' + PARTICIPANT;
  var saved = {};
  try { saved = JSON.parse(localStorage.getItem(store) || '{}') || {}; } catch (e) { saved = {}; }
  function key(c, p, q) { return c + '|' + p + '|' + q; }
  function radios() { return document.querySelectorAll('input[type=radio]'); }
  radios().forEach(function (r) {
    if (saved[r.name] === r.value) r.checked = true;
    r.addEventListener('change', function () {
      saved[r.name] = r.value;
      try { localStorage.setItem(store, JSON.stringify(saved)); } catch (e) {}
      update();
    });
  });
  function value(c, p, q) {
    var r = document.querySelector('input[name="' + key(c, p, q) + '"]:checked');
    return r ? r.value : '';
  }
  function missing() {
    var n = 0;
    CLIPS.forEach(function (c) {
      POSITIONS.forEach(function (p) {
        var row = document.getElementById('row-' + c + '-' + p), gap = false;
        QUESTIONS.forEach(function (q) { if (!value(c, p, q)) { n++; gap = true; } });
        if (row) row.className = gap ? 'missing' : '';
      });
    });
    return n;
  }
  function update() {
    var n = missing();
    document.getElementById('status').textContent =
        n ? n + ' rating(s) still missing (highlighted).' : 'All ratings given: please download your answers.';
  }
  document.getElementById('download').addEventListener('click', function () {
    var n = missing();
    if (n && !confirm(n + ' rating(s) are missing. Download the answers anyway?')) return;
    var lines = [HEADER];
    CLIPS.forEach(function (c) {
      POSITIONS.forEach(function (p) {
        var row = [STUDY, PARTICIPANT, c, p];
        QUESTIONS.forEach(function (q) { row.push(value(c, p, q)); });
        lines.push(row.join(','));
      });
    });
    var blob = new Blob([lines.join('\n') + '\n'], {type: 'text/csv'});
    var a = document.createElement('a');
    a.href = URL.createObjectURL(blob);
    a.download = 'answers_' + PARTICIPANT + '.csv';
    document.body.appendChild(a);
    a.click();
    setTimeout(function () { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
  });
  update();
})();
)";
}  // namespace

std::string answers_csv_header() {
  std::string h = "study,participant,clip,position";
  for (const char* q : kQuestionIds) h += std::string(",") + q;
  return h;
}

std::string participant_form_html(const StudyKey& key, int64_t p, const StudyText& text) {
  require(p >= 0 && p < int64_t(key.participants.size()), "study", "no such participant");
  const StudyParticipant& part = key.participants[size_t(p)];
  const size_t M = key.methods.size();
  std::string h = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
                  "<meta name=\"viewport\" content=\"width=device-width,initial-scale=1\">\n<title>" +
                  esc(text.title) + " — " + esc(part.id) + "</title>\n<style>" + kStyle + "</style></head><body>\n";
  h += "<h1>" + esc(text.title) + "</h1>\n<p class=\"who\">Participant <b>" + esc(part.id) + "</b> · study " +
       esc(key.study_id) + " · " + std::to_string(part.clip_order.size()) + " videos</p>\n";
  h += "<section id=\"instructions\"><h2>Instructions</h2>\n<p>" + esc(text.intro) + "</p>\n<ol>\n";
  for (int q = 0; q < kQuestions; ++q)
    h += "<li><b>" + esc(text.question_title[q]) + "</b>: " + esc(text.question_text[q]) + "</li>\n";
  h += "</ol>\n<p>" + esc(text.scale) + " Your answers stay in this browser until you press <i>Download answers</i> "
       "at the bottom; send the downloaded CSV file back.</p></section>\n";
  for (size_t k = 0; k < part.clip_order.size(); ++k) {
    const std::string& cid = key.clips[size_t(part.clip_order[k])];
    h += "<div class=\"clip\" id=\"clip-" + esc(cid) + "\"><h2>Video " + std::to_string(k + 1) + " of " +
         std::to_string(part.clip_order.size()) + "</h2>\n<video controls preload=\"metadata\" src=\"" + esc(cid) +
         ".mp4\"></video>\n<table class=\"r\"><tr><th></th>";
    for (int q = 0; q < kQuestions; ++q) h += "<th>" + esc(text.question_title[q]) + "</th>";
    h += "</tr>\n";
    for (size_t i = 0; i < M; ++i) {
      const std::string pos = position_label(int64_t(i));
      h += "<tr id=\"row-" + esc(cid) + "-" + pos + "\"><th>" + pos + "</th>";
      for (int q = 0; q < kQuestions; ++q) {
        h += "<td>";
        const std::string name = cid + "|" + pos + "|" + kQuestionIds[q];
        for (int v = 1; v <= 5; ++v)
          h += "<label><input type=\"radio\" name=\"" + esc(name) + "\" value=\"" + std::to_string(v) + "\">" +
               std::to_string(v) + "</label>";
        h += "</td>";
      }
      h += "</tr>\n";
    }
    h += "</table></div>\n";
  }
  h += "<div id=\"bar\"><button id=\"download\">Download answers (CSV)</button> <span id=\"status\"></span></div>\n";
  // The page's data: ids only, never a method.
  nlohmann::json clips = nlohmann::json::array(), positions = nlohmann::json::array(), qs = nlohmann::json::array();
  for (int64_t c : part.clip_order) clips.push_back(key.clips[size_t(c)]);
  for (size_t i = 0; i < M; ++i) positions.push_back(position_label(int64_t(i)));
  for (const char* q : kQuestionIds) qs.push_back(q);
  h += "<script>\nvar STUDY = " + js(key.study_id) + ", PARTICIPANT = " + js(part.id) +
       ";\nvar CLIPS = " + js(clips) + ", POSITIONS = " + js(positions) + ", QUESTIONS = " + js(qs) +
       ";\nvar HEADER = " + js(answers_csv_header()) + ";" + kScript + "</script>\n</body></html>\n";
  return h;
}

std::string study_index_html(const StudyKey& key, const StudyText& text) {
  std::string h = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + esc(text.title) +
                  "</title>\n<style>" + kStyle + "</style></head><body>\n<h1>" + esc(text.title) +
                  "</h1>\n<p>Study " + esc(key.study_id) + ": " + std::to_string(key.clips.size()) + " videos, " +
                  std::to_string(key.methods.size()) + " figures each. Open your own page:</p>\n<ul>\n";
  for (const auto& p : key.participants)
    h += "<li><a href=\"" + esc(p.id) + "/index.html\">" + esc(p.id) + "</a></li>\n";
  return h + "</ul>\n</body></html>\n";
}

}  // namespace ha2g::study
