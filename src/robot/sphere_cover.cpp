// Sphere covers of solids (urdf.hpp): boxes, cylinders and closed meshes from an adaptive k-d
// subdivision on their signed distance, thinned by a greedy set cover; capsules by spheres along
// the axis.
//
// The bound: a sphere (c, r) reaches at most r + sd(c) beyond the solid (sd: signed distance,
// negative inside). Inside, the ball of radius −sd(c) about c lies in the solid, so a point x of
// the sphere is at most |x − c| + sd(c) from it; outside, x is at most |x − c| + sd(c) from the
// solid's nearest point to c.
//
// 1. Cells: the solid's bounding box is split in two across the longest edge until each cell with
//    centre m and half-diagonal ρ either holds no solid point (sd(m) > ρ: dropped) or has
//    ρ + sd(m) <= max_bulge / 2 (kept). The kept cells hold every point of the solid.
// 2. Spheres: each kept cell's centre m is a candidate sphere of radius max_bulge − sd(m), which
//    holds the cell itself (the radius exceeds ρ). A cell counts as covered by a candidate that
//    holds its 8 corners, hence all of it (a ball is convex). Greedily, the candidate covering the
//    most cells not yet covered is taken, its radius cut to the farthest corner of the cells it
//    takes, until every cell is covered. Each sphere's r + sd(c) is at most max_bulge; the cover's
//    bound is the largest one taken.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "gmapp/core/error.hpp"
#include "gmapp/robot/urdf.hpp"

namespace gmapp::robot {
namespace {

using V = Vec3<double>;

struct Cell {
  V lo, hi;
};

void check_positive(const char* what, double v) {
  if (!(v > 0) || !std::isfinite(v))
    throw Error(std::string(what) + " must be a positive finite number, got " + std::to_string(v));
}

void check_cover_args(double max_bulge, int max_spheres) {
  check_positive("the cover's max_bulge", max_bulge);
  if (max_spheres < 1) throw Error("the cover's max_spheres must be >= 1, got " + std::to_string(max_spheres));
}

/// The farthest point of cell c from p.
double farthest(const Cell& c, const V& p) {
  const double x = std::max(std::abs(p.x - c.lo.x), std::abs(p.x - c.hi.x));
  const double y = std::max(std::abs(p.y - c.lo.y), std::abs(p.y - c.hi.y));
  const double z = std::max(std::abs(p.z - c.lo.z), std::abs(p.z - c.hi.z));
  return std::sqrt(x * x + y * y + z * z);
}

constexpr long kMaxCells = 1L << 18;
/// Containment tests of candidates against cells and bucket lookups (step 2) at most: they grow
/// with the solid's volume over max_bulge³ (deep candidates reach far), which bounds the time.
constexpr long kMaxCellTests = 1L << 24;

[[noreturn]] void too_many(const char* what, double max_bulge, const std::string& count) {
  throw Error(std::string("covering the ") + what + " within " + std::to_string(max_bulge) + " m needs more than " + count +
              ": give a larger max_bulge");
}

/// Step 1: the cells, with their centres' signed distances.
template <class SignedDistance>
void split_cells(const SignedDistance& sd, const Cell& box, double accept, double max_bulge, const char* what,
                 std::vector<Cell>& cells, std::vector<double>& dist) {
  std::vector<Cell> stack = {box};
  long visited = 0;
  while (!stack.empty()) {
    if (++visited > 4 * kMaxCells) too_many(what, max_bulge, std::to_string(kMaxCells) + " cells");
    const Cell c = stack.back();
    stack.pop_back();
    const V half = (c.hi - c.lo) * 0.5;
    const V m = c.lo + half;
    const double rho = norm(half);
    const double d = sd(m);
    if (d > rho * (1 + 1e-12)) continue;  // no point of the solid in the cell
    if (rho + d <= accept) {
      cells.push_back(c);
      dist.push_back(d);
      if (static_cast<long>(cells.size()) > kMaxCells) too_many(what, max_bulge, std::to_string(kMaxCells) + " cells");
      continue;
    }
    Cell a = c, b = c;
    if (half.x >= half.y && half.x >= half.z) {
      a.hi.x = b.lo.x = m.x;
    } else if (half.y >= half.z) {
      a.hi.y = b.lo.y = m.y;
    } else {
      a.hi.z = b.lo.z = m.z;
    }
    stack.push_back(a);
    stack.push_back(b);
  }
}

template <class SignedDistance>
std::vector<CoverSphere> cover_solid(const SignedDistance& sd, const Cell& box, double max_bulge, int max_spheres, double& bulge,
                                     const char* what) {
  std::vector<Cell> cells;
  std::vector<double> dist;
  split_cells(sd, box, max_bulge / 2, max_bulge, what, cells, dist);
  const std::size_t n = cells.size();
  // Step 2. Cells bucketed by centre on a grid of max_bulge (coarser where the box would need
  // more than 2^20 buckets an axis), sorted by bucket, z fastest: a candidate of radius r looks
  // only at the columns of buckets its ball overlaps, a range of the sort each (a cell it holds
  // whole has its centre within r).
  const V extent = box.hi - box.lo;
  const double b = std::max({max_bulge, extent.x / (1 << 20), extent.y / (1 << 20), extent.z / (1 << 20)});
  const auto bucket = [&](double v, double lo) {
    return static_cast<long>(std::clamp(std::floor((v - lo) / b), 0.0, double((1 << 21) - 1)));
  };
  const auto key = [](long ix, long iy, long iz) { return (ix << 42) | (iy << 21) | iz; };
  std::vector<std::pair<long, std::size_t>> sorted(n);
  for (std::size_t i = 0; i < n; ++i) {
    const V m = (cells[i].lo + cells[i].hi) * 0.5;
    sorted[i] = {key(bucket(m.x, box.lo.x), bucket(m.y, box.lo.y), bucket(m.z, box.lo.z)), i};
  }
  std::sort(sorted.begin(), sorted.end());
  std::vector<std::vector<std::size_t>> covers(n);  // candidate i → the cells it holds whole
  long tests = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const V c = (cells[i].lo + cells[i].hi) * 0.5;
    const double r = max_bulge - dist[i];
    const long x0 = bucket(c.x - r, box.lo.x), x1 = bucket(c.x + r, box.lo.x), y0 = bucket(c.y - r, box.lo.y),
               y1 = bucket(c.y + r, box.lo.y), z0 = bucket(c.z - r, box.lo.z), z1 = bucket(c.z + r, box.lo.z);
    for (long ix = x0; ix <= x1; ++ix)
      for (long iy = y0; iy <= y1; ++iy) {
        const auto from = std::lower_bound(sorted.begin(), sorted.end(), std::make_pair(key(ix, iy, z0), std::size_t{0}));
        const auto to = std::lower_bound(from, sorted.end(), std::make_pair(key(ix, iy, z1) + 1, std::size_t{0}));
        tests += 1 + (to - from);
        if (tests > kMaxCellTests)
          too_many(what, max_bulge, std::to_string(kMaxCellTests) + " containment tests of its " + std::to_string(n) + " cells");
        for (auto it = from; it != to; ++it)
          if (farthest(cells[it->second], c) <= r) covers[i].push_back(it->second);
      }
  }
  // Lazy greedy: a candidate's gain only falls as cells get covered.
  std::vector<bool> covered(n, false);
  std::vector<std::pair<std::size_t, std::size_t>> heap;  // (gain, candidate)
  for (std::size_t i = 0; i < n; ++i) heap.push_back({covers[i].size(), i});
  std::make_heap(heap.begin(), heap.end());
  std::vector<CoverSphere> out;
  bulge = 0;
  std::size_t left = n;
  while (left > 0) {
    std::pop_heap(heap.begin(), heap.end());
    const std::size_t i = heap.back().second;
    heap.pop_back();
    std::size_t gain = 0;
    for (std::size_t j : covers[i]) gain += covered[j] ? 0 : 1;
    if (gain == 0) continue;
    if (!heap.empty() && gain < heap.front().first) {
      heap.push_back({gain, i});
      std::push_heap(heap.begin(), heap.end());
      continue;
    }
    const V c = (cells[i].lo + cells[i].hi) * 0.5;
    double r = 0;
    for (std::size_t j : covers[i])
      if (!covered[j]) {
        covered[j] = true;
        --left;
        r = std::max(r, farthest(cells[j], c));
      }
    out.push_back({c, r});
    bulge = std::max(bulge, r + dist[i]);
    if (static_cast<int>(out.size()) > max_spheres) too_many(what, max_bulge, std::to_string(max_spheres) + " spheres");
  }
  return out;
}

double length_of_positive(double x, double y, double z) {
  return std::sqrt(std::max(x, 0.0) * std::max(x, 0.0) + std::max(y, 0.0) * std::max(y, 0.0) +
                   std::max(z, 0.0) * std::max(z, 0.0));
}

// The closest point of triangle abc to p (the Voronoi-region walk over vertices, edges, face).
V closest_on_triangle(const V& p, const V& a, const V& b, const V& c) {
  const V ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const V bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
  const V cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const double denom = va + vb + vc;
  if (!(denom > 0)) return a;  // a degenerate triangle: its vertices' nearest is close enough
  return a + ab * (vb / denom) + ac * (vc / denom);
}

// The solid angle of triangle abc seen from p, signed by its orientation (the formula of Van
// Oosterom and Strackee); a closed, outward-oriented mesh sums to 4π inside and 0 outside.
double solid_angle(const V& p, const V& a, const V& b, const V& c) {
  const V x = a - p, y = b - p, z = c - p;
  const double lx = norm(x), ly = norm(y), lz = norm(z);
  const double num = dot(x, cross(y, z));
  const double den = lx * ly * lz + dot(x, y) * lz + dot(y, z) * lx + dot(z, x) * ly;
  return 2 * std::atan2(num, den);
}

}  // namespace

std::vector<CoverSphere> cover_box(const V& size, double max_bulge, int max_spheres, double& bulge) {
  check_positive("a box's size x", size.x);
  check_positive("a box's size y", size.y);
  check_positive("a box's size z", size.z);
  check_cover_args(max_bulge, max_spheres);
  const V h = size * 0.5;
  const auto sd = [h](const V& p) {
    const double qx = std::abs(p.x) - h.x, qy = std::abs(p.y) - h.y, qz = std::abs(p.z) - h.z;
    return length_of_positive(qx, qy, qz) + std::min(std::max(qx, std::max(qy, qz)), 0.0);
  };
  return cover_solid(sd, {-h, h}, max_bulge, max_spheres, bulge, "box");
}

std::vector<CoverSphere> cover_cylinder(double radius, double length, double max_bulge, int max_spheres, double& bulge) {
  check_positive("a cylinder's radius", radius);
  check_positive("a cylinder's length", length);
  check_cover_args(max_bulge, max_spheres);
  const double l = length / 2;
  const auto sd = [radius, l](const V& p) {
    const double dr = std::sqrt(p.x * p.x + p.y * p.y) - radius, dz = std::abs(p.z) - l;
    return length_of_positive(dr, dz, 0) + std::min(std::max(dr, dz), 0.0);
  };
  return cover_solid(sd, {V(-radius, -radius, -l), V(radius, radius, l)}, max_bulge, max_spheres, bulge, "cylinder");
}

std::vector<CoverSphere> cover_capsule(double radius, double length, double max_bulge, int max_spheres, double& bulge) {
  check_positive("a capsule's radius", radius);
  if (!(length >= 0) || !std::isfinite(length))
    throw Error("a capsule's length must be a finite number >= 0, got " + std::to_string(length));
  check_cover_args(max_bulge, max_spheres);
  // n spheres at spacing s along the axis, radius √(R² + (s/2)²): a point within R of the axis
  // between two centres is within that of the nearer one, the end caps lie in the end spheres,
  // and no sphere reaches more than √(R² + (s/2)²) − R beyond the capsule.
  const double reach = std::sqrt(max_bulge * max_bulge + 2 * radius * max_bulge);  // the largest s/2
  const double gaps = std::max(1.0, std::ceil(length / (2 * reach)));
  if (gaps + 1 > max_spheres)
    throw Error("covering the capsule within " + std::to_string(max_bulge) + " m needs more than " + std::to_string(max_spheres) +
                " spheres: give a larger max_bulge");
  const int n = length > 0 ? static_cast<int>(gaps) + 1 : 1;
  const double s = n > 1 ? length / (n - 1) : 0;
  const double r = std::sqrt(radius * radius + s * s / 4);
  bulge = r - radius;
  std::vector<CoverSphere> out;
  for (int i = 0; i < n; ++i) out.push_back({V(0, 0, -length / 2 + s * i), r});
  return out;
}

std::vector<CoverSphere> cover_mesh(const std::vector<V>& vertices, const std::vector<int>& triangles, double max_bulge,
                                    int max_spheres, double& bulge) {
  check_cover_args(max_bulge, max_spheres);
  if (vertices.empty() || triangles.empty() || triangles.size() % 3 != 0)
    throw Error("a mesh to cover needs vertices and a whole number of triangles, got " + std::to_string(vertices.size()) +
                " vertices and " + std::to_string(triangles.size()) + " indices");
  V lo = vertices[0], hi = vertices[0];
  for (const V& v : vertices) {
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) throw Error("a mesh vertex is not finite");
    lo = V(std::min(lo.x, v.x), std::min(lo.y, v.y), std::min(lo.z, v.z));
    hi = V(std::max(hi.x, v.x), std::max(hi.y, v.y), std::max(hi.z, v.z));
  }
  for (int i : triangles)
    if (i < 0 || i >= static_cast<int>(vertices.size())) throw Error("a mesh triangle index is out of range");
  const std::size_t nt = triangles.size() / 3;
  const auto sd = [&](const V& p) {
    double best = INFINITY, angle = 0;
    for (std::size_t t = 0; t < nt; ++t) {
      const V& a = vertices[triangles[3 * t]];
      const V& b = vertices[triangles[3 * t + 1]];
      const V& c = vertices[triangles[3 * t + 2]];
      best = std::min(best, squared_norm(p - closest_on_triangle(p, a, b, c)));
      angle += solid_angle(p, a, b, c);
    }
    const double d = std::sqrt(best);
    // Winding number |angle / 4π| above one half: inside (either orientation of the triangles).
    return std::abs(angle) > 2 * 3.141592653589793 ? -d : d;
  };
  // A flat mesh has a zero-width box: give every side some width so that its cells have a centre.
  const double pad = 1e-9 + 1e-9 * norm(hi - lo);
  return cover_solid(sd, {lo - V(pad, pad, pad), hi + V(pad, pad, pad)}, max_bulge, max_spheres, bulge, "mesh");
}

}  // namespace gmapp::robot
