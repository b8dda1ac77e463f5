// libavformat inputs (see container.h): files and in-memory images, probing, stream summaries, and
// FFmpeg's own log turned into the detail of our one-line errors instead of lines on stderr.
#include "media/container.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/avutil.h>
#include <libswresample/swresample.h>
#include <libswscale/swscale.h>
}

#include <sys/stat.h>

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <mutex>

#include "common/error.h"

namespace ha2g::media {
namespace {

// FFmpeg prints demuxer and decoder complaints on stderr; we keep the last error-level one of this
// thread to put it into the Error instead (errors are one line). HA2G_FFMPEG_LOG=1 shows everything.
thread_local std::string g_last_message;

void log_callback(void* avcl, int level, const char* fmt, va_list vl) {
  static const bool verbose = std::getenv("HA2G_FFMPEG_LOG") != nullptr;
  if (verbose) {
    av_log_default_callback(avcl, level, fmt, vl);
    return;
  }
  if (level > AV_LOG_ERROR) return;
  char buf[512];
  std::vsnprintf(buf, sizeof buf, fmt, vl);
  std::string s = buf;
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  if (!s.empty()) g_last_message = s;
}

void install_log() {
  static std::once_flag once;
  std::call_once(once, [] { av_log_set_callback(log_callback); });
}

// The error text: FFmpeg's code, plus its last log line when that says more.
std::string detail(int code) {
  std::string s = av_error_string(code);
  if (!g_last_message.empty() && g_last_message != s) s += " (" + g_last_message + ")";
  return s;
}

constexpr int kIoBuffer = 1 << 16;
constexpr unsigned kMaxStreams = 64;  // real files have a handful; a crafted one could declare thousands

}  // namespace

struct Container::Io {
  std::string data;
  int64_t pos = 0;
  AVIOContext* avio = nullptr;
  ~Io() {
    if (avio) {
      av_freep(&avio->buffer);
      avio_context_free(&avio);
    }
  }
  static int read(void* opaque, uint8_t* buf, int size) {
    auto* io = static_cast<Io*>(opaque);
    const int64_t left = int64_t(io->data.size()) - io->pos;
    if (left <= 0) return AVERROR_EOF;
    const int n = int(std::min<int64_t>(size, left));
    std::memcpy(buf, io->data.data() + io->pos, size_t(n));
    io->pos += n;
    return n;
  }
  static int64_t seek(void* opaque, int64_t offset, int whence) {
    auto* io = static_cast<Io*>(opaque);
    const int64_t size = int64_t(io->data.size());
    if (whence & AVSEEK_SIZE) return size;
    whence &= ~AVSEEK_FORCE;
    int64_t base = whence == SEEK_SET ? 0 : whence == SEEK_CUR ? io->pos : whence == SEEK_END ? size : -1;
    if (base < 0) return AVERROR(EINVAL);
    const int64_t p = base + offset;
    if (p < 0 || p > size) return AVERROR(EINVAL);
    io->pos = p;
    return p;
  }
};

std::string av_error_string(int code) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(code, buf, sizeof buf);
  return buf;
}

std::string ffmpeg_versions() {
  auto v = [](unsigned x) {
    return std::to_string(AV_VERSION_MAJOR(x)) + "." + std::to_string(AV_VERSION_MINOR(x)) + "." +
           std::to_string(AV_VERSION_MICRO(x));
  };
  return "FFmpeg " + std::string(av_version_info()) + " (libavformat " + v(avformat_version()) + ", libavcodec " +
         v(avcodec_version()) + ", libswresample " + v(swresample_version()) + ", libswscale " + v(swscale_version()) +
         ")";
}

std::string StreamSummary::describe() const {
  std::string s = codec;
  if (type == "audio") s += " " + std::to_string(sample_rate) + " Hz " + std::to_string(channels) + " ch";
  if (type == "video") s += " " + std::to_string(width) + "x" + std::to_string(height);
  if (is_cover_art) s += " cover art";
  if (!language.empty() && language != "und") s += " (" + language + ")";
  return s;
}

std::unique_ptr<Container> Container::open(const std::string& path) {
  install_log();
  std::error_code ec;
  require(std::filesystem::exists(path, ec), path, "no such file");
  require(!std::filesystem::is_directory(path, ec), path, "is a directory, not a media file");
  const auto size = std::filesystem::file_size(path, ec);
  require(!ec, path, "cannot read: " + ec.message());
  require(size > 0, path, "empty file (0 bytes)");
  std::unique_ptr<Container> c(new Container());
  c->name_ = path;
  c->fmt_ = avformat_alloc_context();
  require(c->fmt_ != nullptr, path, "out of memory");
  c->fmt_->max_streams = kMaxStreams;
  g_last_message.clear();
  int rc = avformat_open_input(&c->fmt_, path.c_str(), nullptr, nullptr);  // frees fmt_ on failure
  if (rc < 0) fail(path, "not a media file FFmpeg can read: " + detail(rc));
  c->probe();
  return c;
}

std::unique_ptr<Container> Container::open_bytes(std::string bytes, const std::string& name) {
  install_log();
  require(!bytes.empty(), name, "empty file (0 bytes)");
  std::unique_ptr<Container> c(new Container());
  c->name_ = name;
  c->io_ = std::make_unique<Io>();
  c->io_->data = std::move(bytes);
  auto* buf = static_cast<unsigned char*>(av_malloc(kIoBuffer));
  require(buf != nullptr, name, "out of memory");
  c->io_->avio = avio_alloc_context(buf, kIoBuffer, 0, c->io_.get(), &Io::read, nullptr, &Io::seek);
  if (!c->io_->avio) {
    av_free(buf);
    fail(name, "out of memory");
  }
  c->fmt_ = avformat_alloc_context();
  require(c->fmt_ != nullptr, name, "out of memory");
  c->fmt_->pb = c->io_->avio;
  c->fmt_->flags |= AVFMT_FLAG_CUSTOM_IO;
  c->fmt_->max_streams = kMaxStreams;
  g_last_message.clear();
  int rc = avformat_open_input(&c->fmt_, name.c_str(), nullptr, nullptr);
  if (rc < 0) fail(name, "not a media file FFmpeg can read: " + detail(rc));
  c->probe();
  return c;
}

Container::~Container() {
  if (fmt_) avformat_close_input(&fmt_);
}

void Container::probe() {
  int rc = avformat_find_stream_info(fmt_, nullptr);
  if (rc < 0) fail(name_, "cannot read the streams: " + detail(rc));
  require(fmt_->nb_streams <= kMaxStreams, name_, "too many streams (" + std::to_string(fmt_->nb_streams) + ")");
  for (unsigned i = 0; i < fmt_->nb_streams; ++i) {
    const AVStream* st = fmt_->streams[i];
    const AVCodecParameters* p = st->codecpar;
    StreamSummary s;
    s.index = int(i);
    const char* t = av_get_media_type_string(p->codec_type);
    s.type = t ? t : "unknown";
    s.codec = avcodec_get_name(p->codec_id);
    s.sample_rate = p->sample_rate;
    s.channels = p->ch_layout.nb_channels;
    s.width = p->width;
    s.height = p->height;
    if (const AVDictionaryEntry* e = av_dict_get(st->metadata, "language", nullptr, 0)) s.language = e->value;
    s.is_default = (st->disposition & AV_DISPOSITION_DEFAULT) != 0;
    s.is_cover_art = (st->disposition & AV_DISPOSITION_ATTACHED_PIC) != 0;
    streams_.push_back(s);
  }
}

AVStream* Container::stream(int index) const {
  require(index >= 0 && unsigned(index) < fmt_->nb_streams, name_, "no stream " + std::to_string(index));
  return fmt_->streams[index];
}

std::vector<int> Container::audio_streams() const {
  std::vector<int> v;
  for (const auto& s : streams_)
    if (s.type == "audio") v.push_back(s.index);
  return v;
}

std::vector<int> Container::video_streams() const {
  std::vector<int> v;
  for (const auto& s : streams_)
    if (s.type == "video" && !s.is_cover_art) v.push_back(s.index);
  return v;
}

std::string Container::format_name() const { return fmt_->iformat && fmt_->iformat->name ? fmt_->iformat->name : "?"; }

std::string Container::describe_streams() const {
  if (streams_.empty()) return "no streams";
  std::string out;
  for (const char* type : {"video", "audio", "subtitle", "data", "attachment"}) {
    std::vector<std::string> items;
    for (const auto& s : streams_)
      if (s.type == type) items.push_back(s.describe());
    if (items.empty()) continue;
    if (!out.empty()) out += ", ";
    out += std::to_string(items.size()) + " " + type + (items.size() == 1 ? " stream (" : " streams (");
    for (size_t i = 0; i < items.size(); ++i) {
      if (i) out += "; ";
      out += items[i];
    }
    out += ")";
  }
  return out;
}

double Container::stream_start_s(int index) const {
  const AVStream* st = stream(index);
  if (st->start_time == AV_NOPTS_VALUE) return 0;
  double s = double(st->start_time) * av_q2d(st->time_base);
  if (fmt_->start_time != AV_NOPTS_VALUE) s -= double(fmt_->start_time) / AV_TIME_BASE;
  return s;
}

double Container::declared_duration_s(int index) const {
  if (fmt_->duration_estimation_method == AVFMT_DURATION_FROM_BITRATE) return -1;
  const AVStream* st = stream(index);
  if (st->duration != AV_NOPTS_VALUE && st->duration > 0) return double(st->duration) * av_q2d(st->time_base);
  if (fmt_->duration != AV_NOPTS_VALUE && fmt_->duration > 0) return double(fmt_->duration) / AV_TIME_BASE;
  return -1;
}

}  // namespace ha2g::media
