// PCD reader: v0.7 (and the 0.5/0.6 headers), DATA ascii / binary / binary_compressed (LZF).
// Only x, y, z are kept; the other fields are skipped whatever their SIZE, TYPE and COUNT.
// binary is little-endian, point after point; binary_compressed is two little-endian uint32
// (compressed size, uncompressed size) and an LZF block that holds the fields one after another
// (all x, then all y, ...). Declared sizes are checked against the file, and POINTS against
// ReadLimits::max_points, before anything is allocated.
#if GMAPP_HAVE_LZF
#include <lzf.h>
#endif

#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "file_bytes.hpp"
#include "gmapp/perception/io.hpp"

namespace gmapp::perception {
namespace {

struct Field {
  std::string name;
  std::size_t size = 4;
  char type = 'F';
  std::size_t count = 1;
};

enum class Data { ascii, binary, binary_compressed };

struct Header {
  std::vector<Field> fields;
  std::uint64_t width = 0, height = 0, points = 0;
  bool have_width = false, have_height = false, have_points = false;
  double viewpoint[7] = {0, 0, 0, 1, 0, 0, 0};
  Data data = Data::ascii;
  std::size_t payload = 0;  // first byte after the DATA line
};

std::string join(const std::vector<std::string_view>& w, std::size_t from) {
  std::string s;
  for (std::size_t i = from; i < w.size(); ++i) s += (i > from ? " " : "") + std::string(w[i]);
  return s;
}

Header parse_header(const std::string& path, const std::string& bytes) {
  Header h;
  std::size_t pos = 0, line_no = 0;
  bool have_fields = false, have_size = false, have_type = false, have_count = false, have_data = false;
  std::vector<std::string_view> sizes, types, counts;
  auto fail = [&](const std::string& what) -> Error {
    return Error(path + ": PCD header line " + std::to_string(line_no) + ": " + what);
  };
  while (pos < bytes.size()) {
    std::size_t nl = bytes.find('\n', pos);
    if (nl == std::string::npos) nl = bytes.size();
    std::string_view line(bytes.data() + pos, nl - pos);
    pos = nl + 1 > bytes.size() ? bytes.size() : nl + 1;
    ++line_no;
    const std::vector<std::string_view> w = detail::split_words(line);
    if (w.empty() || w[0].front() == '#') continue;
    const std::string_view key = w[0];
    auto one_u64 = [&](std::uint64_t& v) {
      if (w.size() != 2 || !detail::parse_u64(w[1], v))
        throw fail("expected \"" + std::string(key) + " <non-negative integer>\", got \"" + join(w, 0) + "\"");
    };
    if (key == "VERSION") {
      if (w.size() != 2) throw fail("expected \"VERSION <version>\"");
      const std::string_view v = w[1];
      if (v != "0.7" && v != ".7" && v != "0.6" && v != ".6" && v != "0.5" && v != ".5")
        throw fail("unsupported PCD version \"" + std::string(v) + "\" (0.5, 0.6 and 0.7 are read)");
    } else if (key == "FIELDS" || key == "COLUMNS") {
      if (w.size() < 2) throw fail("FIELDS names no field");
      h.fields.clear();
      for (std::size_t i = 1; i < w.size(); ++i) h.fields.push_back(Field{std::string(w[i]), 4, 'F', 1});
      have_fields = true;
    } else if (key == "SIZE") {
      sizes.assign(w.begin() + 1, w.end());
      have_size = true;
    } else if (key == "TYPE") {
      types.assign(w.begin() + 1, w.end());
      have_type = true;
    } else if (key == "COUNT") {
      counts.assign(w.begin() + 1, w.end());
      have_count = true;
    } else if (key == "WIDTH") {
      one_u64(h.width);
      h.have_width = true;
    } else if (key == "HEIGHT") {
      one_u64(h.height);
      h.have_height = true;
    } else if (key == "POINTS") {
      one_u64(h.points);
      h.have_points = true;
    } else if (key == "VIEWPOINT") {
      if (w.size() != 8) throw fail("expected \"VIEWPOINT tx ty tz qw qx qy qz\"");
      for (int i = 0; i < 7; ++i)
        if (!detail::parse_double(w[1 + i], h.viewpoint[i]) || !std::isfinite(h.viewpoint[i]))
          throw fail("VIEWPOINT value \"" + std::string(w[1 + i]) + "\" is not a finite number");
    } else if (key == "DATA") {
      if (w.size() != 2) throw fail("expected \"DATA <ascii|binary|binary_compressed>\"");
      if (w[1] == "ascii")
        h.data = Data::ascii;
      else if (w[1] == "binary")
        h.data = Data::binary;
      else if (w[1] == "binary_compressed")
        h.data = Data::binary_compressed;
      else
        throw fail("unknown DATA type \"" + std::string(w[1]) + "\" (ascii, binary, binary_compressed are read)");
      have_data = true;
      break;
    } else {
      throw fail("unknown header line \"" + std::string(line.substr(0, 80)) + "\"");
    }
  }
  if (line_no == 0) throw Error(path + ": not a PCD file (empty)");
  if (!have_data) throw Error(path + ": PCD header has no DATA line (not a PCD file, or a truncated header)");
  if (!have_fields) throw Error(path + ": PCD header has no FIELDS line");
  const std::size_t nf = h.fields.size();
  auto check_len = [&](bool have, const std::vector<std::string_view>& v, const char* key) {
    if (have && v.size() != nf)
      throw Error(path + ": PCD " + key + " has " + std::to_string(v.size()) + " entries but FIELDS names " + std::to_string(nf));
  };
  check_len(have_size, sizes, "SIZE");
  check_len(have_type, types, "TYPE");
  check_len(have_count, counts, "COUNT");
  if (h.data != Data::ascii && (!have_size || !have_type)) throw Error(path + ": PCD binary data needs SIZE and TYPE lines");
  for (std::size_t i = 0; i < nf; ++i) {
    Field& f = h.fields[i];
    std::uint64_t v = 0;
    if (have_size) {
      if (!detail::parse_u64(sizes[i], v) || (v != 1 && v != 2 && v != 4 && v != 8))
        throw Error(path + ": PCD SIZE \"" + std::string(sizes[i]) + "\" of field " + f.name + " is not 1, 2, 4 or 8");
      f.size = static_cast<std::size_t>(v);
    }
    if (have_type) {
      if (types[i].size() != 1 || (types[i][0] != 'F' && types[i][0] != 'I' && types[i][0] != 'U'))
        throw Error(path + ": PCD TYPE \"" + std::string(types[i]) + "\" of field " + f.name + " is not F, I or U");
      f.type = types[i][0];
    }
    if (f.type == 'F' && f.size != 4 && f.size != 8)
      throw Error(path + ": PCD field " + f.name + " has TYPE F and SIZE " + std::to_string(f.size) + " (4 or 8)");
    if (have_count) {
      if (!detail::parse_u64(counts[i], v) || v == 0 || v > (1u << 20))
        throw Error(path + ": PCD COUNT \"" + std::string(counts[i]) + "\" of field " + f.name + " is not in 1..2^20");
      f.count = static_cast<std::size_t>(v);
    }
  }
  // Counts: POINTS = WIDTH x HEIGHT (0.5 headers may give POINTS only).
  if (!h.have_points && !h.have_width) throw Error(path + ": PCD header has neither WIDTH nor POINTS");
  if (!h.have_width) h.width = h.points;
  if (!h.have_height) h.height = 1;
  if (h.width > std::numeric_limits<std::uint32_t>::max() || h.height > std::numeric_limits<std::uint32_t>::max())
    throw Error(path + ": PCD WIDTH " + std::to_string(h.width) + " or HEIGHT " + std::to_string(h.height) + " exceeds 2^32 - 1");
  const std::uint64_t wh = h.width * h.height;
  if (!h.have_points) h.points = wh;
  if (wh != h.points)
    throw Error(path + ": PCD POINTS " + std::to_string(h.points) + " is not WIDTH x HEIGHT = " + std::to_string(h.width) +
                " x " + std::to_string(h.height));
  h.payload = pos;
  return h;
}

struct Slot {
  std::size_t field = 0;
  std::size_t offset = 0;  // bytes into a point (binary), values into a point (ascii)
};

double load_value(const unsigned char* p, const Field& f) {
  using detail::load;
  if (f.type == 'F') return f.size == 4 ? static_cast<double>(load<float>(p, false)) : load<double>(p, false);
  if (f.type == 'I') {
    switch (f.size) {
      case 1: return static_cast<std::int8_t>(p[0]);
      case 2: return load<std::int16_t>(p, false);
      case 4: return load<std::int32_t>(p, false);
      default: return static_cast<double>(load<std::int64_t>(p, false));
    }
  }
  switch (f.size) {
    case 1: return p[0];
    case 2: return load<std::uint16_t>(p, false);
    case 4: return load<std::uint32_t>(p, false);
    default: return static_cast<double>(load<std::uint64_t>(p, false));
  }
}

PointCloud read_pcd_file(const std::string& path, const ReadLimits& limits) {
  const std::string bytes = detail::read_file_bytes(path, "PCD");
  const Header h = parse_header(path, bytes);

  // x, y, z and where they are in a point.
  Slot slot[3];
  bool got[3] = {false, false, false};
  std::size_t stride = 0, values = 0;
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    const Field& f = h.fields[i];
    const int k = f.name == "x" ? 0 : f.name == "y" ? 1 : f.name == "z" ? 2 : -1;
    if (k >= 0) {
      if (got[k]) throw Error(path + ": PCD field " + f.name + " is declared twice");
      if (f.count != 1) throw Error(path + ": PCD field " + f.name + " has COUNT " + std::to_string(f.count) + ", expected 1");
      got[k] = true;
      slot[k] = Slot{i, h.data == Data::ascii ? values : stride};
    }
    stride += f.size * f.count;
    values += f.count;
  }
  for (int k = 0; k < 3; ++k)
    if (!got[k]) throw Error(path + ": PCD has no " + std::string(1, "xyz"[k]) + " field");

  const std::size_t rest = bytes.size() - h.payload;
  const std::uint64_t n64 = h.points;
  PointCloud c;
  c.width = static_cast<std::uint32_t>(h.width);
  c.height = static_cast<std::uint32_t>(h.height);
  c.viewpoint = Motorf::from_quaternion(
      static_cast<float>(h.viewpoint[3]), static_cast<float>(h.viewpoint[4]), static_cast<float>(h.viewpoint[5]),
      static_cast<float>(h.viewpoint[6]),
      Vec3<float>(static_cast<float>(h.viewpoint[0]), static_cast<float>(h.viewpoint[1]), static_cast<float>(h.viewpoint[2])));
  {
    const double qn = std::sqrt(h.viewpoint[3] * h.viewpoint[3] + h.viewpoint[4] * h.viewpoint[4] +
                                h.viewpoint[5] * h.viewpoint[5] + h.viewpoint[6] * h.viewpoint[6]);
    if (!(qn > 1e-6)) throw Error(path + ": PCD VIEWPOINT quaternion (qw qx qy qz) is zero");
  }
  if (n64 == 0) return c;
  // After the checks against the file's size (each format's below): a file that cannot hold its
  // points says so first; one that can but has too many is refused by the limit.
  auto check_limit = [&] {
    if (n64 > limits.max_points)
      throw Error(path + ": PCD declares " + std::to_string(n64) + " points, more than the " + std::to_string(limits.max_points) +
                  " a cloud may have (ReadLimits::max_points)");
  };

  if (h.data == Data::ascii) {
    if (n64 > (rest / 2 + 1) / values)
      throw Error(path + ": PCD declares " + std::to_string(n64) + " points of " + std::to_string(values) + " values but only " +
                  std::to_string(rest) + " bytes of ascii data follow");
    check_limit();
    const std::size_t n = static_cast<std::size_t>(n64);
    c.x.resize(n);
    c.y.resize(n);
    c.z.resize(n);
    float* out[3] = {c.x.data(), c.y.data(), c.z.data()};
    detail::Tokens t(bytes.data() + h.payload, bytes.data() + bytes.size());
    std::string_view tok;
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = 0; j < values; ++j) {
        if (!t.next(tok))
          throw Error(path + ": PCD ascii data ends at point " + std::to_string(i) + " of " + std::to_string(n) +
                      " (truncated, or POINTS is wrong)");
        for (int k = 0; k < 3; ++k) {
          if (slot[k].offset != j) continue;
          double d = 0;
          if (!detail::parse_double(tok, d))
            throw Error(path + ": PCD ascii data line " + std::to_string(t.line_of(bytes.data())) + ": \"" +
                        std::string(tok.substr(0, 40)) + "\" is not a number (field " + h.fields[slot[k].field].name + ")");
          out[k][i] = static_cast<float>(d);
        }
      }
    return c;
  }

  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data()) + h.payload;
  if (h.data == Data::binary) {
    if (n64 > rest / stride)
      throw Error(path + ": PCD declares " + std::to_string(n64) + " points of " + std::to_string(stride) + " bytes but only " +
                  std::to_string(rest) + " bytes follow the header (truncated payload)");
    check_limit();
    const std::size_t n = static_cast<std::size_t>(n64);
    c.x.resize(n);
    c.y.resize(n);
    c.z.resize(n);
    float* out[3] = {c.x.data(), c.y.data(), c.z.data()};
    for (int k = 0; k < 3; ++k) {
      const Field& f = h.fields[slot[k].field];
      const unsigned char* p = data + slot[k].offset;
      for (std::size_t i = 0; i < n; ++i, p += stride) out[k][i] = static_cast<float>(load_value(p, f));
    }
    return c;
  }

  // binary_compressed
  if (rest < 8) throw Error(path + ": PCD binary_compressed data has no size words (truncated)");
  const std::uint32_t csize = detail::load<std::uint32_t>(data, false);
  const std::uint32_t usize = detail::load<std::uint32_t>(data + 4, false);
  if (csize > rest - 8)
    throw Error(path + ": PCD binary_compressed block declares " + std::to_string(csize) + " compressed bytes but only " +
                std::to_string(rest - 8) + " follow (truncated payload)");
  if (n64 > std::numeric_limits<std::uint32_t>::max() / stride || n64 * stride != usize)
    throw Error(path + ": PCD binary_compressed block declares " + std::to_string(usize) +
                " uncompressed bytes, but POINTS x point size = " + std::to_string(n64) + " x " + std::to_string(stride) +
                " (LZF size mismatch)");
  // One LZF back-reference (3 bytes) expands to at most 264 bytes: a larger ratio is a corrupt header.
  if (usize / 88 > static_cast<std::uint64_t>(csize) + 1)
    throw Error(path + ": PCD binary_compressed block declares " + std::to_string(usize) + " bytes from " +
                std::to_string(csize) + " compressed bytes, more than LZF can produce");
  check_limit();
  // Not value-initialised: lzf_decompress writes every byte it reports, and a shorter result is refused.
  const std::unique_ptr<unsigned char[]> raw(new unsigned char[usize]);
#if GMAPP_HAVE_LZF
  const unsigned got_bytes = lzf_decompress(data + 8, csize, raw.get(), usize);
#else
  throw Error(path + ": cannot read PCD binary_compressed: this gmapp was built without liblzf (GMAPP_WITH_LZF=OFF)");
  const unsigned got_bytes = 0;
#endif
  if (got_bytes != usize)
    throw Error(path + ": PCD binary_compressed block decompresses to " + std::to_string(got_bytes) + " bytes, expected " +
                std::to_string(usize) + " (corrupt LZF data or size mismatch)");
  const std::size_t n = static_cast<std::size_t>(n64);
  c.x.resize(n);
  c.y.resize(n);
  c.z.resize(n);
  float* out[3] = {c.x.data(), c.y.data(), c.z.data()};
  // Field f starts at n x (the bytes of the fields before it).
  std::vector<std::size_t> start(h.fields.size());
  for (std::size_t i = 0, off = 0; i < h.fields.size(); ++i) {
    start[i] = off;
    off += n * h.fields[i].size * h.fields[i].count;
  }
  for (int k = 0; k < 3; ++k) {
    const Field& f = h.fields[slot[k].field];
    const unsigned char* p = raw.get() + start[slot[k].field];
    for (std::size_t i = 0; i < n; ++i, p += f.size) out[k][i] = static_cast<float>(load_value(p, f));
  }
  return c;
}

}  // namespace

PointCloud read_pcd(const std::string& path, const ReadLimits& limits) {
  return detail::guard_reader(path, "PCD", [&] { return read_pcd_file(path, limits); });
}

PointCloud read_cloud(const std::string& path, const ReadLimits& limits) {
  const std::string e = detail::extension_lower(path);
  if (e == "ply") return read_ply(path, limits);
  if (e == "pcd") return read_pcd(path, limits);
  throw Error(path + ": unknown point cloud extension \"" + e + "\" (expected .ply or .pcd)");
}

}  // namespace gmapp::perception
