// The CPU pipeline's voxelize stage after the voxel indices: the points' indices grouped into the
// occupied voxels, sorted by key (docs/perception.md, "Voxelize"). Private to the library; the
// benchmark's and the tests' alternative groupings (benchmarks/voxel_methods.hpp) share the types
// and run_length.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <functional>
#include <utility>
#include <vector>

#include "gmapp/perception/pipeline.hpp"
#include "parallel.hpp"

namespace gmapp::perception::detail {

/// The voxel indices of the n points that reach the voxelizer (all within the key's index range),
/// struct-of-arrays, and their index box (lo, hi inclusive; meaningful when n > 0).
struct VoxelIndices {
  const std::int32_t *ix = nullptr, *iy = nullptr, *iz = nullptr;
  std::size_t n = 0;
  std::array<std::int32_t, 3> lo{}, hi{};
};

/// The occupied voxels: distinct voxel keys, ascending, and the points each holds (a grouping may
/// saturate a count at 65535, or give 1 for every voxel where min_points is 1: the counts are only
/// compared with min_points).
struct Occupied {
  std::vector<std::uint64_t> keys;
  std::vector<std::uint32_t> counts;
};

/// One way of grouping the indices into occupied voxels; returns the name of the path it took.
/// The library's is RadixVoxelizer; benchmarks and tests swap in others (pipeline_hooks.hpp).
using VoxelGrouping = std::function<const char*(const VoxelIndices&, Occupied&)>;

/// Run-length of a sorted key array into distinct keys and their counts. With several threads:
/// slices aligned to run starts, each written at its slice's start (a slice has at most as many
/// runs as keys), then moved down behind the slices before it — one pass over the keys either way.
template <class K>
void run_length(const K* k, std::size_t n, Occupied& out, const Threads& th = {}) {
  std::vector<std::uint64_t>& keys = out.keys;
  std::vector<std::uint32_t>& counts = out.counts;
  const int T = th.count;
  if (T <= 1 || n < (std::size_t{1} << 14)) {
    keys.clear();
    counts.clear();
    std::size_t i = 0;
    while (i < n) {
      std::size_t j = i + 1;
      while (j < n && k[j] == k[i]) ++j;
      keys.push_back(k[i]);
      counts.push_back(static_cast<std::uint32_t>(j - i));
      i = j;
    }
    return;
  }
  const auto tu = static_cast<std::size_t>(T);
  std::vector<std::size_t> start(tu + 1), runs(tu);
  start[0] = 0;
  start[tu] = n;
  for (std::size_t t = 1; t < tu; ++t) {
    std::size_t b = std::max(n * t / tu, start[t - 1]);
    while (b > 0 && b < n && k[b] == k[b - 1]) ++b;
    start[t] = b;
  }
  keys.resize(n);
  counts.resize(n);
  th.each([&](int ti) {
    const auto t = static_cast<std::size_t>(ti);
    const std::size_t e = start[t + 1];
    std::size_t i = start[t], w = i;
    while (i < e) {
      std::size_t j = i + 1;
      while (j < e && k[j] == k[i]) ++j;
      keys[w] = k[i];
      counts[w] = static_cast<std::uint32_t>(j - i);
      ++w;
      i = j;
    }
    runs[t] = w - start[t];
  });
  std::size_t total = runs[0];
  for (std::size_t t = 1; t < tu; ++t) {
    const std::size_t from = start[t], m = runs[t];
    std::memmove(keys.data() + total, keys.data() + from, m * sizeof(std::uint64_t));
    std::memmove(counts.data() + total, counts.data() + from, m * sizeof(std::uint32_t));
    total += m;
  }
  keys.resize(total);
  counts.resize(total);
}

/// LSD radix sort of n keys < 2^bits, digits of at most 12 bits (as few passes as that allows, the
/// digits as even as possible), ping-ponging between a and b; the result ends up in a. With T
/// threads each pass counts and scatters T slices in parallel (slice t's keys of a digit go after
/// slices < t's: the same stable order as one thread).
template <class K>
void radix_sort(std::vector<K>& a, std::vector<K>& b, std::size_t n, int bits, const Threads& th,
                std::vector<std::uint32_t>& count) {
  if (b.size() < n) b.resize(n);
  if (bits == 0) return;
  const int T = th.count;
  const int passes = (bits + 11) / 12;
  const int digit = (bits + passes - 1) / passes;
  const std::size_t buckets = std::size_t{1} << digit;
  count.resize(buckets * static_cast<std::size_t>(T));
  const auto slice = [&](int t) { return std::pair<std::size_t, std::size_t>(n * t / T, n * (t + 1) / T); };
  for (int shift = 0; shift < bits; shift += digit) {
    const K* src = a.data();
    K* dst = b.data();
    const K mask = static_cast<K>(buckets - 1);
    th.each([&](int t) {
      std::uint32_t* cnt = count.data() + buckets * t;
      std::fill(cnt, cnt + buckets, 0u);
      const auto [i0, i1] = slice(t);
      for (std::size_t i = i0; i < i1; ++i) ++cnt[(src[i] >> shift) & mask];
    });
    std::uint32_t sum = 0;
    for (std::size_t d = 0; d < buckets; ++d)
      for (int t = 0; t < T; ++t) {
        std::uint32_t& c = count[buckets * t + d];
        const std::uint32_t v = c;
        c = sum;
        sum += v;
      }
    th.each([&](int t) {
      std::uint32_t* cnt = count.data() + buckets * t;
      const auto [i0, i1] = slice(t);
      for (std::size_t i = i0; i < i1; ++i) dst[cnt[(src[i] >> shift) & mask]++] = src[i];
    });
    a.swap(b);
  }
}

/// The library's grouping (docs/perception.md): the indices made compact over their index box,
/// c = ((ix − lx)·ny + (iy − ly))·nz + (iz − lz) (order-preserving), then counted into a dense grid
/// where the box has few cells a point, marked in an occupancy bitmap where min_points is 1 and the
/// points are coherent, else LSD radix sorted (32-bit keys where they fit) and run-length counted;
/// the compact keys are mapped back to voxel keys per distinct voxel. Its buffers are kept between
/// runs (no allocation once warm).
class RadixVoxelizer {
 public:
  /// Returns the path taken: "none" (no point), "dense", "bitmap", "radix32" or "radix64".
  const char* group(const VoxelIndices& in, int min_points, const Threads& th, Occupied& out) {
    if (in.n == 0) {
      out.keys.clear();
      out.counts.clear();
      return "none";
    }
    const Box b(in);
    const char* path = nullptr;
    if (b.cells <= 4 * static_cast<std::uint64_t>(in.n) && b.cells <= (std::uint64_t{1} << 26) && min_points <= 65535) {
      count_dense(in, b, out);
      path = "dense";
    } else if (b.bits <= 32) {  // half the memory traffic
      path = group32(in, b, min_points, th, out);
    } else {
      group64(in, b, th, out);
      path = "radix64";
    }
    to_voxel_keys(b, th, out.keys);
    return path;
  }

 private:
  // The index box: compact keys run over nx·ny·nz cells; bx, by, bz are its low corner, biased as
  // in voxel_key.
  struct Box {
    explicit Box(const VoxelIndices& in) : lo(in.lo) {
      nx = static_cast<std::uint64_t>(in.hi[0] - lo[0]) + 1;
      ny = static_cast<std::uint64_t>(in.hi[1] - lo[1]) + 1;
      nz = static_cast<std::uint64_t>(in.hi[2] - lo[2]) + 1;
      cells = nx * ny * nz;  // <= 2^63
      while (bits < 64 && (std::uint64_t{1} << bits) < cells) ++bits;
      bx = static_cast<std::uint64_t>(lo[0] + kVoxelIndexBias);
      by = static_cast<std::uint64_t>(lo[1] + kVoxelIndexBias);
      bz = static_cast<std::uint64_t>(lo[2] + kVoxelIndexBias);
    }
    std::array<std::int32_t, 3> lo;
    std::uint64_t nx = 0, ny = 0, nz = 0, cells = 0, bx = 0, by = 0, bz = 0;
    int bits = 0;
  };

  // Few cells for the points (a coarse voxel, a compact cloud): count into a dense grid in
  // compact-key order and read the occupied cells back in that order — the radix sort's result
  // without sorting. Counts saturate at 65535 (min_points is at most that here).
  void count_dense(const VoxelIndices& in, const Box& b, Occupied& out) {
    dense_.assign(static_cast<std::size_t>(b.cells), 0);
    std::uint16_t* d = dense_.data();
    const auto ny32 = static_cast<std::uint32_t>(b.ny), nz32 = static_cast<std::uint32_t>(b.nz);
    for (std::size_t i = 0; i < in.n; ++i) {
      std::uint16_t& cnt =
          d[(static_cast<std::uint32_t>(in.ix[i] - b.lo[0]) * ny32 + static_cast<std::uint32_t>(in.iy[i] - b.lo[1])) * nz32 +
            static_cast<std::uint32_t>(in.iz[i] - b.lo[2])];
      cnt = static_cast<std::uint16_t>(cnt + (cnt != 0xFFFFu));
    }
    out.keys.clear();
    out.counts.clear();
    const std::size_t nc = static_cast<std::size_t>(b.cells);
    for (std::size_t j = 0; j < nc; ++j) {
      if (d[j] == 0) continue;
      out.keys.push_back(j);
      out.counts.push_back(d[j]);
    }
  }

  // 32-bit compact keys: the occupancy bitmap where it pays, else the radix sort.
  const char* group32(const VoxelIndices& in, const Box& b, int min_points, const Threads& th, Occupied& out) {
    const std::size_t n = in.n;
    if (keys32_.size() < n) keys32_.resize(n);
    std::uint32_t* k32 = keys32_.data();
    const auto ny32 = static_cast<std::uint32_t>(b.ny), nz32 = static_cast<std::uint32_t>(b.nz);
    const int T = th.count;
    th.each([&](int t) {
      // Locals and restrict: the compiler vectorises this only when it may assume no aliasing.
      const std::int32_t* __restrict X = in.ix;
      const std::int32_t* __restrict Y = in.iy;
      const std::int32_t* __restrict Z = in.iz;
      std::uint32_t* __restrict K = k32;
      const std::int32_t l0 = b.lo[0], l1 = b.lo[1], l2 = b.lo[2];
      const std::size_t i1 = n * (t + 1) / T;
      for (std::size_t i = n * t / T; i < i1; ++i)
        K[i] = (static_cast<std::uint32_t>(X[i] - l0) * ny32 + static_cast<std::uint32_t>(Y[i] - l1)) * nz32 +
               static_cast<std::uint32_t>(Z[i] - l2);
    });
    if (takes_bitmap(b, min_points, n)) {
      mark_bitmap(b, n, th, out);
      return "bitmap";
    }
    radix_sort(keys32_, tmp32_, n, b.bits, th, radix_count_);
    run_length(keys32_.data(), n, out, th);
    return "radix32";
  }

  // Occupancy only, where min_points is 1 (a voxel's count then does not matter) and the points
  // are coherent (a depth image's neighbours fall into nearby cells; measured on every 8th
  // consecutive pair). Scattered points (a random cloud) miss the cache on every bit and sort
  // faster.
  bool takes_bitmap(const Box& b, int min_points, std::size_t n) const {
    bool bitmap = min_points == 1 && b.cells <= (std::uint64_t{1} << 31) && b.cells <= 128 * static_cast<std::uint64_t>(n);
    if (bitmap) {
      const std::uint32_t* k32 = keys32_.data();
      std::size_t pairs = 0, near = 0;
      for (std::size_t i = 8; i < n; i += 8, ++pairs)
        near += (k32[i] > k32[i - 1] ? k32[i] - k32[i - 1] : k32[i - 1] - k32[i]) < 512u;
      bitmap = 8 * near >= 3 * pairs;  // at least 3 in 8 (the fused rig cloud at 1 cm: 48 %; a random cloud: ~0)
    }
    return bitmap;
  }

  // One bit a cell in compact-key order, set by the thread that owns its word range, read back in
  // order — the sorted distinct keys without a sort. Words are cleared as they are read, so the
  // bitmap is all zeros between runs.
  void mark_bitmap(const Box& b, std::size_t n, const Threads& th, Occupied& out) {
    const int T = th.count;
    const std::uint32_t* k32 = keys32_.data();
    const std::size_t words = static_cast<std::size_t>((b.cells + 63) / 64);
    if (occupancy_.size() < words) occupancy_.resize(words, 0);
    // Everything that allocates comes before the first bit is set: nothing may throw while the
    // bitmap holds bits (it must be all zeros for the next run).
    std::vector<std::size_t> found(static_cast<std::size_t>(T) + 1, 0);
    out.keys.reserve(n);
    out.counts.reserve(n);
    std::uint64_t* bm = occupancy_.data();
    const auto word_begin = [&](int t) { return words * static_cast<std::size_t>(t) / static_cast<std::size_t>(T); };
    // Setting bits: every thread reads all keys and keeps its own words, so at most 4 do it.
    const int Ts = std::min(T, 4);
    const auto set_begin = [&](int t) { return words * static_cast<std::size_t>(t) / static_cast<std::size_t>(Ts); };
    th.each([&](int t) {
      if (t >= Ts) return;
      const std::uint64_t b0 = std::uint64_t{set_begin(t)} * 64, b1 = std::uint64_t{set_begin(t + 1)} * 64;
      if (Ts == 1) {
        for (std::size_t i = 0; i < n; ++i) bm[k32[i] >> 6] |= std::uint64_t{1} << (k32[i] & 63u);
      } else {
        for (std::size_t i = 0; i < n; ++i) {
          const std::uint32_t k = k32[i];
          if (k >= b0 && k < b1) bm[k >> 6] |= std::uint64_t{1} << (k & 63u);
        }
      }
    });
    th.each([&](int t) {
      std::size_t c = 0;
      for (std::size_t w = word_begin(t); w < word_begin(t + 1); ++w) c += static_cast<std::size_t>(__builtin_popcountll(bm[w]));
      found[static_cast<std::size_t>(t) + 1] = c;
    });
    for (int t = 0; t < T; ++t) found[static_cast<std::size_t>(t) + 1] += found[static_cast<std::size_t>(t)];
    out.keys.resize(found[static_cast<std::size_t>(T)]);
    out.counts.assign(out.keys.size(), 1u);  // occupied (counts are not kept: min_points is 1)
    std::uint64_t* okk = out.keys.data();
    th.each([&](int t) {
      std::size_t o = found[static_cast<std::size_t>(t)];
      for (std::size_t w = word_begin(t); w < word_begin(t + 1); ++w) {
        std::uint64_t v = bm[w];
        if (v == 0) continue;
        bm[w] = 0;
        while (v) {
          okk[o++] = std::uint64_t{w} * 64 + static_cast<std::uint64_t>(__builtin_ctzll(v));
          v &= v - 1;
        }
      }
    });
  }

  // 64-bit compact keys, radix sorted.
  void group64(const VoxelIndices& in, const Box& b, const Threads& th, Occupied& out) {
    const std::size_t n = in.n;
    if (keys_.size() < n) keys_.resize(n);
    std::uint64_t* kk = keys_.data();
    for (std::size_t i = 0; i < n; ++i)
      kk[i] = (static_cast<std::uint64_t>(in.ix[i] - b.lo[0]) * b.ny + static_cast<std::uint64_t>(in.iy[i] - b.lo[1])) * b.nz +
              static_cast<std::uint64_t>(in.iz[i] - b.lo[2]);
    radix_sort(keys_, tmp_, n, b.bits, th, radix_count_);
    run_length(keys_.data(), n, out, th);
  }

  // Compact keys back to voxel keys, a slice a thread (32-bit divisions where they fit).
  static void to_voxel_keys(const Box& b, const Threads& th, std::vector<std::uint64_t>& keys) {
    const std::size_t nk = keys.size();
    std::uint64_t* ok = keys.data();
    const int T = th.count;
    th.each([&](int t) {
      const std::size_t j0 = nk * t / T, j1 = nk * (t + 1) / T;
      if (b.cells <= (std::uint64_t{1} << 32)) {
        const auto ny32 = static_cast<std::uint32_t>(b.ny), nz32 = static_cast<std::uint32_t>(b.nz);
        for (std::size_t j = j0; j < j1; ++j) {
          const auto key = static_cast<std::uint32_t>(ok[j]);
          const std::uint32_t z = key % nz32, yx = key / nz32, y = yx % ny32, x = yx / ny32;
          ok[j] = ((x + b.bx) << (2 * kVoxelKeyBits)) | ((y + b.by) << kVoxelKeyBits) | (z + b.bz);
        }
      } else {
        for (std::size_t j = j0; j < j1; ++j) {
          const std::uint64_t key = ok[j];
          const std::uint64_t z = key % b.nz, yx = key / b.nz, y = yx % b.ny, x = yx / b.ny;
          ok[j] = ((x + b.bx) << (2 * kVoxelKeyBits)) | ((y + b.by) << kVoxelKeyBits) | (z + b.bz);
        }
      }
    });
  }

  std::vector<std::uint64_t> keys_, tmp_;  ///< 64-bit compact keys and the sort's other half
  std::vector<std::uint32_t> keys32_, tmp32_;
  std::vector<std::uint32_t> radix_count_;
  std::vector<std::uint16_t> dense_;  ///< per-cell counts (saturating)
  std::vector<std::uint64_t> occupancy_;  ///< one bit a cell (all zero between runs)
};

}  // namespace gmapp::perception::detail
