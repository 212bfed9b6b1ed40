// Depth images (16-bit single-channel PNG through libpng, TIFF through libtiff), the intrinsics
// string and the pinhole back-projection.
#include <png.h>
#if GMAPP_HAVE_TIFF
#include <tiffio.h>
#endif

#include <algorithm>
#include <csetjmp>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "file_bytes.hpp"
#include "stages.hpp"
#include "gmapp/perception/io.hpp"

namespace gmapp::perception {
namespace {

// Decoded images are capped at ReadLimits::max_pixels (2^28 by default, 512 MiB of uint16); the
// compressed data must also be able to hold them (deflate expands at most ~1032:1, LZW ~3600:1,
// PackBits 64:1): at most 4096 decoded bytes a byte of the file, plus 64 KiB. TIFF tiles, decoded
// one at a time into a buffer of their own, obey the same two rules.
constexpr std::uint64_t kMaxRatio = 4096;

bool dimensions_ok(std::uint64_t w, std::uint64_t h, std::uint64_t file_size, std::uint64_t max_pixels) {
  return w > 0 && h > 0 && w <= max_pixels && h <= max_pixels && w * h <= max_pixels &&
         w * h * 2 <= file_size * kMaxRatio + 65536;
}

// what: "" for the image, "tiles of " for a TIFF's tile size.
void check_dimensions(const std::string& path, std::uint64_t w, std::uint64_t h, std::uint64_t file_size, const char* kind,
                      std::uint64_t max_pixels, const char* what = "") {
  if (dimensions_ok(w, h, file_size, max_pixels)) return;
  const std::string dims = std::string(what) + std::to_string(w) + " x " + std::to_string(h) + " pixels";
  if (w == 0 || h == 0) throw Error(path + ": " + kind + " has an empty " + (*what ? "tile" : "image") + " (" + dims + ")");
  if (w > max_pixels || h > max_pixels || w * h > max_pixels)
    throw Error(path + ": " + kind + " declares " + dims + ", more than the " + std::to_string(max_pixels) +
                " pixels this reader accepts (ReadLimits::max_pixels)");
  throw Error(path + ": " + kind + " declares " + dims + ", more than a " + std::to_string(file_size) +
              "-byte file can hold (at most " + std::to_string(kMaxRatio) + " decoded bytes a byte of the file)");
}

// ---- PNG ----------------------------------------------------------------------------------------

struct PngCtx {
  const std::string* bytes = nullptr;
  std::size_t pos = 0;
  char message[256] = {0};
  bool truncated = false;
  // results, set by png_decode (objects owned here, outside the frame that calls setjmp)
  png_uint_32 width = 0, height = 0;
  int bit_depth = 0, color_type = 0;
  std::vector<unsigned char> pixels;
  std::vector<png_bytep> rows;
  std::size_t row_bytes = 0;
};

void png_error_fn(png_structp png, png_const_charp msg) {
  auto* c = static_cast<PngCtx*>(png_get_error_ptr(png));
  std::snprintf(c->message, sizeof c->message, "%s", msg ? msg : "unknown error");
  png_longjmp(png, 1);
}
void png_warning_fn(png_structp, png_const_charp) {}

void png_read_fn(png_structp png, png_bytep out, png_size_t n) {
  auto* c = static_cast<PngCtx*>(png_get_io_ptr(png));
  if (c->bytes->size() - c->pos < n) {
    c->truncated = true;
    png_error(png, "the file ends early (truncated)");
  }
  std::memcpy(out, c->bytes->data() + c->pos, n);
  c->pos += n;
}

const char* png_color_name(int t) {
  switch (t) {
    case PNG_COLOR_TYPE_GRAY: return "grayscale";
    case PNG_COLOR_TYPE_GRAY_ALPHA: return "grayscale+alpha";
    case PNG_COLOR_TYPE_RGB: return "RGB";
    case PNG_COLOR_TYPE_RGB_ALPHA: return "RGBA";
    case PNG_COLOR_TYPE_PALETTE: return "palette";
    default: return "unknown";
  }
}

// The chunk list, walked before libpng sees the file: every chunk must fit in the rest of the file
// (libpng allocates, and zeroes, what a text chunk's length declares before it finds the data
// missing: 2 GB for a 41-byte file), and a chunk other than IDAT may declare at most
// limits.max_png_chunk_bytes. Stops at IEND; chunk types, CRCs and order are libpng's to check.
void png_check_chunks(const std::string& path, const std::string& bytes, const ReadLimits& limits) {
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  for (std::size_t pos = 8;;) {
    if (bytes.size() - pos < 8)
      throw Error(path + ": cannot decode PNG: the file ends at byte " + std::to_string(bytes.size()) +
                  " inside a chunk header, before IEND (truncated)");
    const unsigned char* p = b + pos;
    const std::uint32_t len = (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
    std::string type(4, '?');
    for (int i = 0; i < 4; ++i) {
      const unsigned char c = p[4 + i];
      if ((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z')) type[static_cast<std::size_t>(i)] = static_cast<char>(c);
    }
    const std::string where = "chunk " + type + " at byte " + std::to_string(pos);
    const std::size_t left = bytes.size() - pos - 8;  // data and CRC
    if (len > 0x7fffffffu)
      throw Error(path + ": cannot decode PNG: " + where + " declares " + std::to_string(len) +
                  " bytes, more than a PNG chunk may hold (2^31 - 1)");
    if (left < 4 || len > left - 4)
      throw Error(path + ": cannot decode PNG: " + where + " declares " + std::to_string(len) + " bytes but only " +
                  std::to_string(left < 4 ? 0 : left - 4) + " follow its header and CRC (truncated file or corrupt length)");
    if (type != "IDAT" && len > limits.max_png_chunk_bytes)
      throw Error(path + ": cannot decode PNG: " + where + " declares " + std::to_string(len) + " bytes, more than the " +
                  std::to_string(limits.max_png_chunk_bytes) +
                  " a chunk other than IDAT may hold (ReadLimits::max_png_chunk_bytes)");
    pos += 12 + static_cast<std::size_t>(len);
    if (type == "IEND") return;
  }
}

enum class PngStatus { ok, libpng_error, not_depth, too_large, row_size };

// The only frame that calls setjmp: it builds no C++ object (no string, nothing with a destructor);
// everything it fills lives in ctx, and messages are written by the caller.
PngStatus png_decode(png_structp png, png_infop info, PngCtx& ctx, std::uint64_t max_pixels) {
  if (setjmp(png_jmpbuf(png))) return PngStatus::libpng_error;
  png_set_read_fn(png, &ctx, png_read_fn);
  png_read_info(png, info);
  ctx.width = png_get_image_width(png, info);
  ctx.height = png_get_image_height(png, info);
  ctx.bit_depth = png_get_bit_depth(png, info);
  ctx.color_type = png_get_color_type(png, info);
  if (ctx.bit_depth != 16 || ctx.color_type != PNG_COLOR_TYPE_GRAY) return PngStatus::not_depth;
  if (!dimensions_ok(ctx.width, ctx.height, ctx.bytes->size(), max_pixels)) return PngStatus::too_large;
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  ctx.row_bytes = png_get_rowbytes(png, info);
  if (ctx.row_bytes != static_cast<std::size_t>(ctx.width) * 2) return PngStatus::row_size;
  ctx.pixels.resize(ctx.row_bytes * ctx.height);
  ctx.rows.resize(ctx.height);
  for (png_uint_32 v = 0; v < ctx.height; ++v) ctx.rows[v] = ctx.pixels.data() + ctx.row_bytes * v;
  png_read_image(png, ctx.rows.data());
  png_read_end(png, nullptr);
  return PngStatus::ok;
}

DepthImage read_png(const std::string& path, const ReadLimits& limits) {
  const std::string bytes = detail::read_file_bytes(path, "PNG");
  if (bytes.size() < 8 || png_sig_cmp(reinterpret_cast<png_const_bytep>(bytes.data()), 0, 8) != 0)
    throw Error(path + ": not a PNG file (bad signature)");
  png_check_chunks(path, bytes, limits);
  PngCtx ctx;
  ctx.bytes = &bytes;
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &ctx, png_error_fn, png_warning_fn);
  if (!png) throw Error(path + ": libpng could not start");
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    throw Error(path + ": libpng could not start");
  }
  // libpng's own limits, behind png_check_chunks and dimensions_ok: the image's sides, and what one
  // chunk may allocate. Every ancillary chunk (text, ICC profile, EXIF, ... ; tRNS aside) is
  // skipped unread: nothing of a depth image is in them, and none is then decompressed or stored.
  const auto side = static_cast<png_uint_32>(std::min<std::uint64_t>(limits.max_pixels, 0x7fffffffu));
  png_set_user_limits(png, side, side);
  png_set_chunk_malloc_max(png, limits.max_png_chunk_bytes);
#ifdef PNG_HANDLE_AS_UNKNOWN_SUPPORTED
  png_set_keep_unknown_chunks(png, PNG_HANDLE_CHUNK_NEVER, nullptr, -1);
#endif
  PngStatus st = PngStatus::libpng_error;
  try {
    st = png_decode(png, info, ctx, limits.max_pixels);
  } catch (...) {  // bad_alloc from our own buffers
    png_destroy_read_struct(&png, &info, nullptr);
    throw;
  }
  png_destroy_read_struct(&png, &info, nullptr);
  switch (st) {
    case PngStatus::ok: break;
    case PngStatus::libpng_error: throw Error(path + ": cannot decode PNG: " + ctx.message);
    case PngStatus::not_depth:
      throw Error(path + ": not a 16-bit single-channel PNG (bit depth " + std::to_string(ctx.bit_depth) + ", colour type " +
                  png_color_name(ctx.color_type) + ")");
    case PngStatus::too_large: check_dimensions(path, ctx.width, ctx.height, bytes.size(), "PNG", limits.max_pixels); break;
    case PngStatus::row_size: throw Error(path + ": unexpected PNG row size " + std::to_string(ctx.row_bytes));
  }
  if (st != PngStatus::ok) throw Error(path + ": PNG image size refused");
  DepthImage d;
  d.width = ctx.width;
  d.height = ctx.height;
  d.data.resize(static_cast<std::size_t>(d.width) * d.height);
  const unsigned char* p = ctx.pixels.data();
  for (std::size_t i = 0; i < d.data.size(); ++i, p += 2)  // PNG samples are big-endian
    d.data[i] = static_cast<std::uint16_t>((p[0] << 8) | p[1]);
  return d;
}

// ---- TIFF ---------------------------------------------------------------------------------------
#if GMAPP_HAVE_TIFF

struct TiffMessages {
  std::string first;
};

// Called by libtiff (C): nothing may leave it.
void tiff_format(TiffMessages* m, const char* module, const char* fmt, va_list ap) noexcept {
  if (!m || !m->first.empty()) return;
  char buf[512];
  std::vsnprintf(buf, sizeof buf, fmt, ap);
  try {
    m->first = (module && *module ? std::string(module) + ": " : std::string()) + buf;
  } catch (...) {
  }
}

#if TIFFLIB_VERSION >= 20221213  // libtiff 4.5: per-handle handlers and an allocation cap
int tiff_error_r(TIFF*, void* user, const char* module, const char* fmt, va_list ap) {
  tiff_format(static_cast<TiffMessages*>(user), module, fmt, ap);
  return 1;
}
int tiff_warning_r(TIFF*, void*, const char*, const char*, va_list) { return 1; }
#else
thread_local TiffMessages* g_tiff_messages = nullptr;
void tiff_error_global(const char* module, const char* fmt, va_list ap) { tiff_format(g_tiff_messages, module, fmt, ap); }
void tiff_warning_global(const char*, const char*, va_list) {}
#endif

struct TiffCloser {
  TIFF* t;
  ~TiffCloser() {
    if (t) TIFFClose(t);
  }
};

// Every strip (or tile) must lie inside the file, checked before any is read: libtiff would
// otherwise clamp a lying byte count and try it anyway.
void check_striles(const std::string& path, TIFF* t, std::uint64_t file_size, bool tiled) {
#if TIFFLIB_VERSION >= 20191103  // libtiff 4.1: TIFFGetStrileOffset / TIFFGetStrileByteCount
  const std::uint32_t n = tiled ? TIFFNumberOfTiles(t) : TIFFNumberOfStrips(t);
  for (std::uint32_t s = 0; s < n; ++s) {
    const std::uint64_t off = TIFFGetStrileOffset(t, s), bc = TIFFGetStrileByteCount(t, s);
    if (off > file_size || bc > file_size - off)
      throw Error(path + ": TIFF " + (tiled ? "tile " : "strip ") + std::to_string(s) + " of " + std::to_string(n) +
                  " declares " + std::to_string(bc) + " bytes at offset " + std::to_string(off) + ", past the end of the " +
                  std::to_string(file_size) + "-byte file (truncated or corrupt)");
  }
#else
  (void)path, (void)t, (void)file_size, (void)tiled;
#endif
}

DepthImage read_tiff(const std::string& path, const ReadLimits& limits) {
  // The size bounds the image it may declare; libtiff itself reads the file.
  detail::require_regular_file(path, "TIFF");
  std::uint64_t file_size = 0;
  {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) throw Error(path + ": cannot open TIFF file (" + std::strerror(errno) + ")");
    std::fseek(f, 0, SEEK_END);
    const long s = std::ftell(f);
    std::fclose(f);
    if (s < 0) throw Error(path + ": cannot read TIFF file");
    file_size = static_cast<std::uint64_t>(s);
  }
  TiffMessages msgs;
#if TIFFLIB_VERSION >= 20221213
  TIFFOpenOptions* opts = TIFFOpenOptionsAlloc();
  TIFFOpenOptionsSetErrorHandlerExtR(opts, tiff_error_r, &msgs);
  TIFFOpenOptionsSetWarningHandlerExtR(opts, tiff_warning_r, nullptr);
  // libtiff's own buffers (directory, strip arrays, codec state, a strip's raw bytes) may each take
  // what the decoded image may, and never less than 64 MiB.
  const std::uint64_t max_alloc = std::max<std::uint64_t>(limits.max_pixels * 2, 64u << 20);
  TIFFOpenOptionsSetMaxSingleMemAlloc(
      opts, static_cast<tmsize_t>(std::min<std::uint64_t>(max_alloc, std::numeric_limits<tmsize_t>::max())));
  TiffCloser tc{TIFFOpenExt(path.c_str(), "r", opts)};
  TIFFOpenOptionsFree(opts);
#else  // older libtiff: process-wide handlers, restored on the way out
  struct Handlers {
    TIFFErrorHandler e, w;
    ~Handlers() {
      TIFFSetErrorHandler(e);
      TIFFSetWarningHandler(w);
      g_tiff_messages = nullptr;
    }
  };
  g_tiff_messages = &msgs;
  const Handlers restore{TIFFSetErrorHandler(tiff_error_global), TIFFSetWarningHandler(tiff_warning_global)};
  TiffCloser tc{TIFFOpen(path.c_str(), "r")};
#endif
  auto why = [&]() { return msgs.first.empty() ? std::string("libtiff gave no reason") : msgs.first; };
  if (!tc.t) throw Error(path + ": cannot read TIFF: " + why());
  TIFF* t = tc.t;

  std::uint32_t w = 0, h = 0;
  std::uint16_t bps = 0, spp = 1, fmt = SAMPLEFORMAT_UINT;
  if (!TIFFGetField(t, TIFFTAG_IMAGEWIDTH, &w) || !TIFFGetField(t, TIFFTAG_IMAGELENGTH, &h))
    throw Error(path + ": TIFF has no image width or length");
  TIFFGetFieldDefaulted(t, TIFFTAG_BITSPERSAMPLE, &bps);
  TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLESPERPIXEL, &spp);
  TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLEFORMAT, &fmt);
  if (bps != 16 || spp != 1 || fmt != SAMPLEFORMAT_UINT)
    throw Error(path + ": not a 16-bit unsigned single-channel TIFF (" + std::to_string(bps) + " bits, " + std::to_string(spp) +
                " samples per pixel, sample format " + std::to_string(fmt) + ")");
  check_dimensions(path, w, h, file_size, "TIFF", limits.max_pixels);
  const bool tiled = TIFFIsTiled(t) != 0;
  std::uint32_t tw = 0, th = 0;
  if (tiled) {
    if (!TIFFGetField(t, TIFFTAG_TILEWIDTH, &tw) || !TIFFGetField(t, TIFFTAG_TILELENGTH, &th) || tw == 0 || th == 0)
      throw Error(path + ": tiled TIFF without a tile size");
    check_dimensions(path, tw, th, file_size, "TIFF", limits.max_pixels, "tiles of ");
    const tmsize_t ts = TIFFTileSize(t);
    if (ts != static_cast<tmsize_t>(tw) * th * 2) throw Error(path + ": unexpected TIFF tile size " + std::to_string(ts));
  } else if (TIFFScanlineSize(t) != static_cast<tmsize_t>(w) * 2) {
    throw Error(path + ": unexpected TIFF scanline size " + std::to_string(TIFFScanlineSize(t)));
  }
  check_striles(path, t, file_size, tiled);

  // Every strip and tile is decoded into a buffer of exactly its size (libtiff decodes no more than
  // it is given; samples come back in host byte order).
  DepthImage d;
  d.width = w;
  d.height = h;
  d.data.assign(static_cast<std::size_t>(w) * h, 0);
  if (tiled) {
    const tmsize_t ts = static_cast<tmsize_t>(tw) * th * 2;
    std::vector<std::uint16_t> tile(static_cast<std::size_t>(tw) * th);
    for (std::uint32_t y0 = 0; y0 < h; y0 += th)
      for (std::uint32_t x0 = 0; x0 < w; x0 += tw) {
        if (TIFFReadEncodedTile(t, TIFFComputeTile(t, x0, y0, 0, 0), tile.data(), ts) != ts)
          throw Error(path + ": cannot decode TIFF tile at (" + std::to_string(x0) + ", " + std::to_string(y0) + "): " + why());
        for (std::uint32_t y = y0; y < std::min(h, y0 + th); ++y)
          for (std::uint32_t x = x0; x < std::min(w, x0 + tw); ++x)
            d.data[static_cast<std::size_t>(y) * w + x] = tile[static_cast<std::size_t>(y - y0) * tw + (x - x0)];
      }
    return d;
  }
  std::uint32_t rps = 0;
  TIFFGetFieldDefaulted(t, TIFFTAG_ROWSPERSTRIP, &rps);
  if (rps == 0 || rps > h) rps = h;
  const std::uint64_t strips = (std::uint64_t{h} + rps - 1) / rps;
  if (TIFFNumberOfStrips(t) != strips)
    throw Error(path + ": TIFF has " + std::to_string(TIFFNumberOfStrips(t)) + " strips, expected " + std::to_string(strips) +
                " for " + std::to_string(h) + " rows of " + std::to_string(rps) + " a strip");
  for (std::uint32_t s = 0; s < strips; ++s) {
    const std::uint32_t v0 = s * rps, rows = std::min(rps, h - v0);
    const tmsize_t want = static_cast<tmsize_t>(rows) * w * 2;
    const tmsize_t got = TIFFReadEncodedStrip(t, s, d.data.data() + static_cast<std::size_t>(v0) * w, want);
    if (got != want)
      throw Error(path + ": cannot decode TIFF strip " + std::to_string(s) + " of " + std::to_string(strips) + " (rows " +
                  std::to_string(v0) + " to " + std::to_string(v0 + rows - 1) +
                  "): " + (got < 0 ? why() : std::to_string(got) + " of " + std::to_string(want) + " bytes"));
  }
  return d;
}

#else
DepthImage read_tiff(const std::string& path, const ReadLimits&) {
  throw Error(path +
              ": cannot read TIFF: this gmapp was built without libtiff (GMAPP_WITH_TIFF=OFF); "
              "use a PNG depth image or rebuild with libtiff");
}
#endif

}  // namespace

DepthImage read_depth(const std::string& path, const ReadLimits& limits) {
  const std::string e = detail::extension_lower(path);
  if (e == "png") return detail::guard_reader(path, "PNG", [&] { return read_png(path, limits); });
  if (e == "tif" || e == "tiff") return detail::guard_reader(path, "TIFF", [&] { return read_tiff(path, limits); });
  throw Error(path + ": unknown depth image extension \"" + e + "\" (expected .png, .tif or .tiff)");
}

Intrinsics parse_intrinsics(const std::string& text) {
  std::vector<std::string_view> parts;
  std::string_view s(text);
  for (std::size_t b = 0;;) {
    const std::size_t c = s.find(',', b);
    parts.push_back(s.substr(b, c == std::string_view::npos ? std::string_view::npos : c - b));
    if (c == std::string_view::npos) break;
    b = c + 1;
  }
  if (parts.size() != 4)
    throw Error("intrinsics \"" + text + "\": expected 4 comma-separated numbers fx,fy,cx,cy, got " +
                std::to_string(parts.size()));
  float v[4];
  const char* names[4] = {"fx", "fy", "cx", "cy"};
  for (int i = 0; i < 4; ++i) {
    std::string_view p = parts[static_cast<std::size_t>(i)];
    while (!p.empty() && detail::is_space(p.front())) p.remove_prefix(1);
    while (!p.empty() && detail::is_space(p.back())) p.remove_suffix(1);
    double d = 0;
    if (!detail::parse_double(p, d) || !std::isfinite(d) || std::fabs(d) > 1e7)
      throw Error("intrinsics \"" + text + "\": " + names[i] + " = \"" + std::string(p) + "\" is not a finite number");
    v[i] = static_cast<float>(d);
  }
  if (!(v[0] > 0) || !(v[1] > 0)) throw Error("intrinsics \"" + text + "\": fx and fy must be > 0");
  return Intrinsics{v[0], v[1], v[2], v[3]};
}

PointCloud back_project(const DepthImage& d, const Intrinsics& k, float scale) {
  if (!(k.fx > 0) || !(k.fy > 0) || !std::isfinite(k.fx) || !std::isfinite(k.fy))
    throw Error("back_project: fx and fy must be finite and > 0, got " + std::to_string(k.fx) + ", " + std::to_string(k.fy));
  if (!std::isfinite(k.cx) || !std::isfinite(k.cy)) throw Error("back_project: cx and cy must be finite");
  if (!(scale > 0) || !std::isfinite(scale))
    throw Error("back_project: scale must be finite and > 0, got " + std::to_string(scale));
  const std::size_t n = static_cast<std::size_t>(d.width) * d.height;
  if (d.data.size() != n)
    throw Error("back_project: the depth image holds " + std::to_string(d.data.size()) + " values, not " +
                std::to_string(d.width) + " x " + std::to_string(d.height));
  PointCloud c;
  c.width = d.width;
  c.height = d.height;
  c.x.resize(n);
  c.y.resize(n);
  c.z.resize(n);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const stages::Camera cam{k.fx, k.fy, k.cx, k.cy, scale};
  for (std::uint32_t v = 0; v < d.height; ++v) {
    for (std::uint32_t u = 0; u < d.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * d.width + u;
      const std::uint16_t raw = d.data[i];
      if (raw == 0) {
        c.x[i] = c.y[i] = c.z[i] = nan;
        continue;
      }
      stages::back_project(cam, raw, u, v, c.x[i], c.y[i], c.z[i]);
    }
  }
  return c;
}

}  // namespace gmapp::perception
