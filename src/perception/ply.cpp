// PLY reader: ascii, binary_little_endian, binary_big_endian. Only the vertex element's x, y, z are
// kept; every other element before it is skipped (list properties included), everything after it
// is never read. Declared counts are checked against the bytes that follow the header before
// anything is read or allocated (check_counts), and the vertices against ReadLimits::max_points.
#include <cmath>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "file_bytes.hpp"
#include "gmapp/perception/io.hpp"

namespace gmapp::perception {
namespace {

using detail::Tokens;

enum class Scalar { i8, u8, i16, u16, i32, u32, f32, f64 };

bool scalar_from_name(std::string_view n, Scalar& s) {
  if (n == "char" || n == "int8")
    s = Scalar::i8;
  else if (n == "uchar" || n == "uint8")
    s = Scalar::u8;
  else if (n == "short" || n == "int16")
    s = Scalar::i16;
  else if (n == "ushort" || n == "uint16")
    s = Scalar::u16;
  else if (n == "int" || n == "int32")
    s = Scalar::i32;
  else if (n == "uint" || n == "uint32")
    s = Scalar::u32;
  else if (n == "float" || n == "float32")
    s = Scalar::f32;
  else if (n == "double" || n == "float64")
    s = Scalar::f64;
  else
    return false;
  return true;
}

std::size_t scalar_size(Scalar s) {
  switch (s) {
    case Scalar::i8:
    case Scalar::u8: return 1;
    case Scalar::i16:
    case Scalar::u16: return 2;
    case Scalar::i32:
    case Scalar::u32:
    case Scalar::f32: return 4;
    case Scalar::f64: return 8;
  }
  return 0;
}

double load_scalar(const unsigned char* p, Scalar s, bool big) {
  using detail::load;
  switch (s) {
    case Scalar::i8: return static_cast<double>(static_cast<std::int8_t>(p[0]));
    case Scalar::u8: return static_cast<double>(p[0]);
    case Scalar::i16: return load<std::int16_t>(p, big);
    case Scalar::u16: return load<std::uint16_t>(p, big);
    case Scalar::i32: return load<std::int32_t>(p, big);
    case Scalar::u32: return load<std::uint32_t>(p, big);
    case Scalar::f32: return static_cast<double>(load<float>(p, big));
    case Scalar::f64: return load<double>(p, big);
  }
  return 0.0;
}

struct Property {
  std::string name;
  bool list = false;
  Scalar type = Scalar::f32;  // the value type (of the items, for a list)
  Scalar count_type = Scalar::u8;  // lists only
};
struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> props;
  /// Bytes of one item when it has no list property; the fewest bytes of one item otherwise.
  std::size_t min_bytes() const {
    std::size_t n = 0;
    for (const Property& p : props) n += p.list ? scalar_size(p.count_type) : scalar_size(p.type);
    return n;
  }
  bool has_list() const {
    for (const Property& p : props)
      if (p.list) return true;
    return false;
  }
};

enum class Format { ascii, binary_le, binary_be };

struct Header {
  Format format = Format::ascii;
  std::vector<Element> elements;
  std::size_t payload = 0;  // offset of the first byte after "end_header\n"
};

Header parse_header(const std::string& path, const std::string& bytes) {
  Header h;
  std::size_t pos = 0;
  std::size_t line_no = 0;
  bool have_format = false;
  bool ended = false;
  auto fail = [&](const std::string& what) -> Error {
    return Error(path + ": PLY header line " + std::to_string(line_no) + ": " + what);
  };
  while (pos < bytes.size()) {
    std::size_t nl = bytes.find('\n', pos);
    if (nl == std::string::npos) nl = bytes.size();
    std::string_view line(bytes.data() + pos, nl - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos = nl + 1 > bytes.size() ? bytes.size() : nl + 1;
    ++line_no;
    if (line_no == 1) {
      if (line != "ply") throw Error(path + ": not a PLY file (the first line is not \"ply\")");
      continue;
    }
    const std::vector<std::string_view> w = detail::split_words(line);
    if (w.empty()) continue;
    const std::string_view key = w[0];
    if (key == "comment" || key == "obj_info") continue;
    if (key == "format") {
      if (w.size() != 3) throw fail("expected \"format <ascii|binary_little_endian|binary_big_endian> 1.0\"");
      if (w[1] == "ascii")
        h.format = Format::ascii;
      else if (w[1] == "binary_little_endian")
        h.format = Format::binary_le;
      else if (w[1] == "binary_big_endian")
        h.format = Format::binary_be;
      else
        throw fail("unknown format \"" + std::string(w[1]) + "\"");
      if (w[2] != "1.0" && w[2] != "1") throw fail("unsupported PLY version \"" + std::string(w[2]) + "\"");
      have_format = true;
    } else if (key == "element") {
      Element e;
      if (w.size() != 3 || !detail::parse_u64(w[2], e.count))
        throw fail("expected \"element <name> <count>\", got \"" + std::string(line) + "\"");
      e.name = std::string(w[1]);
      h.elements.push_back(std::move(e));
    } else if (key == "property") {
      if (h.elements.empty()) throw fail("a property before any element");
      Property p;
      if (w.size() == 5 && w[1] == "list") {
        p.list = true;
        if (!scalar_from_name(w[2], p.count_type) || !scalar_from_name(w[3], p.type))
          throw fail("unknown list property types in \"" + std::string(line) + "\"");
        if (p.count_type == Scalar::f32 || p.count_type == Scalar::f64)
          throw fail("a list count must have an integer type, got \"" + std::string(w[2]) + "\"");
        p.name = std::string(w[4]);
      } else if (w.size() == 3) {
        if (!scalar_from_name(w[1], p.type)) throw fail("unknown property type \"" + std::string(w[1]) + "\"");
        p.name = std::string(w[2]);
      } else {
        throw fail("expected \"property <type> <name>\" or \"property list <count type> <type> <name>\"");
      }
      h.elements.back().props.push_back(std::move(p));
    } else if (key == "end_header") {
      if (w.size() != 1) throw fail("unexpected words after end_header");
      ended = true;
      break;
    } else {
      throw fail("unknown header line \"" + std::string(line) + "\"");
    }
  }
  if (line_no == 0) throw Error(path + ": not a PLY file (empty)");
  if (!ended) throw Error(path + ": PLY header has no end_header line");
  if (!have_format) throw Error(path + ": PLY header has no format line");
  h.payload = pos;
  return h;
}

struct Xyz {
  std::size_t ix = 0, iy = 0, iz = 0;
};

Xyz find_xyz(const std::string& path, const Element& v) {
  Xyz r;
  bool got[3] = {false, false, false};
  for (std::size_t i = 0; i < v.props.size(); ++i) {
    const std::string& n = v.props[i].name;
    const int k = n == "x" ? 0 : n == "y" ? 1 : n == "z" ? 2 : -1;
    if (k < 0) continue;
    if (v.props[i].list) throw Error(path + ": PLY vertex property " + n + " is a list, expected a scalar");
    if (got[k]) throw Error(path + ": PLY vertex property " + n + " is declared twice");
    got[k] = true;
    (k == 0 ? r.ix : k == 1 ? r.iy : r.iz) = i;
  }
  for (int k = 0; k < 3; ++k)
    if (!got[k]) throw Error(path + ": PLY vertex element has no " + std::string(1, "xyz"[k]) + " property");
  return r;
}

std::string items(std::uint64_t n, const std::string& what) { return std::to_string(n) + " " + what; }

// Every element up to the vertex element is walked item by item: before any of that, the counts
// they declare must fit, together, in the bytes after the header. A binary item takes at least its
// fewest bytes (a list property at least its count), an ascii item at least one value a property,
// and a value at least 2 bytes (a character and a separator; the last one may end the file). Items
// without properties take no bytes at all: an element of them may declare at most one item per
// byte of the whole file (so a 67-byte file cannot have the reader count to 10^10).
void check_counts(const std::string& path, const std::string& bytes, const Header& h, std::size_t vi) {
  const bool ascii = h.format == Format::ascii;
  const std::uint64_t rest = bytes.size() - h.payload;
  std::uint64_t budget = ascii ? rest / 2 + 1 : rest;  // values (ascii) or bytes (binary) left
  for (std::size_t ei = 0; ei <= vi; ++ei) {
    const Element& e = h.elements[ei];
    const std::string what = ei == vi ? "PLY declares " + items(e.count, "vertices")
                                      : "PLY element \"" + e.name + "\" declares " + items(e.count, "items");
    if (e.props.empty()) {
      if (e.count > bytes.size())
        throw Error(path + ": " + what + " without properties, more than a " + std::to_string(bytes.size()) +
                    "-byte file may declare (one such item per byte of the file)");
      continue;
    }
    const std::uint64_t per = ascii ? e.props.size() : e.min_bytes();
    if (e.count > budget / per) {
      if (ascii)
        throw Error(path + ": " + what + " of " + std::to_string(per) + " values but the file holds only " +
                    std::to_string(rest) + " bytes of ascii data" + (ei > 0 ? " for all its elements" : "") +
                    " (truncated or wrong count)");
      throw Error(path + ": " + what + " of at least " + std::to_string(per) + " bytes but only " + std::to_string(budget) +
                  " bytes remain" + (ei > 0 ? " after the elements before it" : "") + " (truncated payload or wrong count)");
    }
    budget -= e.count * per;
  }
}

// ---- binary ------------------------------------------------------------------------------------

PointCloud read_binary(const std::string& path, const std::string& bytes, const Header& h, std::size_t vi) {
  const bool big = h.format == Format::binary_be;
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  std::size_t pos = h.payload;
  const std::size_t end = bytes.size();
  auto truncated = [&](const Element& e, std::uint64_t item) -> Error {
    return Error(path + ": PLY payload truncated in element \"" + e.name + "\" at item " + std::to_string(item) + " of " +
                 std::to_string(e.count) + " (file is " + std::to_string(end) + " bytes)");
  };
  // Skips (or, for the vertex element, visits) one item with list properties, bounds-checked.
  auto walk_item = [&](const Element& e, std::uint64_t item, std::size_t* prop_offsets) {
    for (std::size_t k = 0; k < e.props.size(); ++k) {
      const Property& p = e.props[k];
      if (prop_offsets) prop_offsets[k] = pos;
      if (!p.list) {
        const std::size_t s = scalar_size(p.type);
        if (end - pos < s) throw truncated(e, item);
        pos += s;
        continue;
      }
      const std::size_t cs = scalar_size(p.count_type);
      if (end - pos < cs) throw truncated(e, item);
      const double c = load_scalar(data + pos, p.count_type, big);
      pos += cs;
      if (c < 0)
        throw Error(path + ": PLY element \"" + e.name + "\" item " + std::to_string(item) + ": negative list length " +
                    std::to_string(static_cast<long long>(c)));
      const std::uint64_t n = static_cast<std::uint64_t>(c);
      const std::size_t s = scalar_size(p.type);
      if (n > (end - pos) / s) throw truncated(e, item);
      pos += static_cast<std::size_t>(n) * s;
    }
  };

  for (std::size_t ei = 0; ei < vi; ++ei) {
    const Element& e = h.elements[ei];
    const std::size_t mb = e.min_bytes();
    if (mb == 0) continue;
    if (e.count > (end - pos) / mb)
      throw Error(path + ": PLY element \"" + e.name + "\" declares " + items(e.count, "items") + " of at least " +
                  std::to_string(mb) + " bytes but only " + std::to_string(end - pos) + " bytes remain");
    if (!e.has_list()) {
      pos += static_cast<std::size_t>(e.count) * mb;
      continue;
    }
    for (std::uint64_t i = 0; i < e.count; ++i) walk_item(e, i, nullptr);
  }

  const Element& v = h.elements[vi];
  const Xyz xyz = find_xyz(path, v);
  const std::size_t mb = v.min_bytes();
  if (v.count > (end - pos) / mb)
    throw Error(path + ": PLY declares " + items(v.count, "vertices") + " of at least " + std::to_string(mb) +
                " bytes but only " + std::to_string(end - pos) + " bytes follow (truncated payload or wrong count)");
  const std::size_t n = static_cast<std::size_t>(v.count);
  PointCloud c;
  c.x.resize(n);
  c.y.resize(n);
  c.z.resize(n);
  c.width = static_cast<std::uint32_t>(n);
  c.height = 1;
  const Scalar tx = v.props[xyz.ix].type, ty = v.props[xyz.iy].type, tz = v.props[xyz.iz].type;
  if (!v.has_list()) {
    std::size_t ox = 0, oy = 0, oz = 0, off = 0;
    for (std::size_t k = 0; k < v.props.size(); ++k) {
      if (k == xyz.ix) ox = off;
      if (k == xyz.iy) oy = off;
      if (k == xyz.iz) oz = off;
      off += scalar_size(v.props[k].type);
    }
    const unsigned char* p = data + pos;
    for (std::size_t i = 0; i < n; ++i, p += mb) {
      c.x[i] = static_cast<float>(load_scalar(p + ox, tx, big));
      c.y[i] = static_cast<float>(load_scalar(p + oy, ty, big));
      c.z[i] = static_cast<float>(load_scalar(p + oz, tz, big));
    }
    return c;
  }
  std::vector<std::size_t> offs(v.props.size());
  for (std::size_t i = 0; i < n; ++i) {
    walk_item(v, i, offs.data());
    c.x[i] = static_cast<float>(load_scalar(data + offs[xyz.ix], tx, big));
    c.y[i] = static_cast<float>(load_scalar(data + offs[xyz.iy], ty, big));
    c.z[i] = static_cast<float>(load_scalar(data + offs[xyz.iz], tz, big));
  }
  return c;
}

// ---- ascii -------------------------------------------------------------------------------------

PointCloud read_ascii(const std::string& path, const std::string& bytes, const Header& h, std::size_t vi) {
  const char* begin = bytes.data();
  Tokens t(begin + h.payload, begin + bytes.size());
  std::string_view tok;
  auto need = [&](const Element& e, std::uint64_t item, const Property& p) -> double {
    if (!t.next(tok))
      throw Error(path + ": PLY ascii data ends in element \"" + e.name + "\" at item " + std::to_string(item) + " of " +
                  std::to_string(e.count) + " (truncated or wrong count)");
    double d = 0;
    if (!detail::parse_double(tok, d))
      throw Error(path + ": PLY ascii data line " + std::to_string(t.line_of(begin)) + ": \"" + std::string(tok) +
                  "\" is not a number (property " + p.name + " of element \"" + e.name + "\")");
    return d;
  };
  auto list_len = [&](const Element& e, std::uint64_t item, const Property& p) -> std::uint64_t {
    const double c = need(e, item, p);
    if (!(c >= 0) || c != std::floor(c) || c > 4294967295.0)
      throw Error(path + ": PLY ascii data line " + std::to_string(t.line_of(begin)) + ": bad list length \"" + std::string(tok) +
                  "\" (property " + p.name + " of element \"" + e.name + "\")");
    return static_cast<std::uint64_t>(c);
  };
  for (std::size_t ei = 0; ei < vi; ++ei) {
    const Element& e = h.elements[ei];
    if (e.props.empty()) continue;  // nothing to read (check_counts bounded the count)
    for (std::uint64_t i = 0; i < e.count; ++i)
      for (const Property& p : e.props) {
        const std::uint64_t n = p.list ? list_len(e, i, p) : 1;
        for (std::uint64_t k = 0; k < n; ++k) need(e, i, p);
      }
  }
  const Element& v = h.elements[vi];
  const Xyz xyz = find_xyz(path, v);
  PointCloud c;  // check_counts bounded v.count by the ascii data's size
  c.reserve(static_cast<std::size_t>(v.count));
  double val[3] = {0, 0, 0};
  for (std::uint64_t i = 0; i < v.count; ++i) {
    for (std::size_t k = 0; k < v.props.size(); ++k) {
      const Property& p = v.props[k];
      if (p.list) {
        const std::uint64_t n = list_len(v, i, p);
        for (std::uint64_t m = 0; m < n; ++m) need(v, i, p);
        continue;
      }
      const double d = need(v, i, p);
      if (k == xyz.ix)
        val[0] = d;
      else if (k == xyz.iy)
        val[1] = d;
      else if (k == xyz.iz)
        val[2] = d;
    }
    c.push_back(static_cast<float>(val[0]), static_cast<float>(val[1]), static_cast<float>(val[2]));
  }
  c.width = static_cast<std::uint32_t>(c.size());
  c.height = 1;
  return c;
}

}  // namespace

PointCloud read_ply(const std::string& path, const ReadLimits& limits) {
  return detail::guard_reader(path, "PLY", [&] {
    const std::string bytes = detail::read_file_bytes(path, "PLY");
    const Header h = parse_header(path, bytes);
    std::size_t vi = h.elements.size();
    for (std::size_t i = 0; i < h.elements.size(); ++i)
      if (h.elements[i].name == "vertex") {
        vi = i;
        break;
      }
    if (vi == h.elements.size()) throw Error(path + ": PLY header declares no vertex element");
    const std::uint64_t n = h.elements[vi].count;
    if (n > std::numeric_limits<std::uint32_t>::max())
      throw Error(path + ": PLY declares " + std::to_string(n) + " vertices, more than 2^32 - 1");
    find_xyz(path, h.elements[vi]);
    check_counts(path, bytes, h, vi);
    if (n > limits.max_points)
      throw Error(path + ": PLY declares " + items(n, "vertices") + ", more than the " + std::to_string(limits.max_points) +
                  " points a cloud may have (ReadLimits::max_points)");
    return h.format == Format::ascii ? read_ascii(path, bytes, h, vi) : read_binary(path, bytes, h, vi);
  });
}

}  // namespace gmapp::perception
