// Voxel groupings that exist only to be compared with the library's radix grouping
// (src/perception/voxelize.hpp): std::sort of the 64-bit keys, and an open-addressing hash of key →
// count. bench_perception times the pipeline with each (BM_Pipeline/method:M); the perception tests
// check that each gives the library's voxels. Both run on one thread, and both give the same
// voxels, in the same order, as the library.
//
//   Pipeline p(settings);
//   bench::use_voxel_method(p, bench::VoxelMethod::hash);
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "gmapp/perception/pipeline.hpp"
#include "../src/perception/pipeline_hooks.hpp"  // the pipeline's seam for a grouping (not installed)
#include "../src/perception/voxelize.hpp"

namespace gmapp::perception::bench {

enum class VoxelMethod {
  radix,  ///< the library's (dense counts, occupancy bitmap or LSD radix sort over a compact index box)
  sort,  ///< std::sort of the 64-bit keys
  hash,  ///< open-addressing hash of key → count, then std::sort of the distinct keys
};
inline const char* voxel_method_name(VoxelMethod m) {
  return m == VoxelMethod::radix ? "radix" : m == VoxelMethod::sort ? "sort" : "hash";
}

/// The points' 64-bit voxel keys, in point order.
inline void voxel_keys(const detail::VoxelIndices& in, std::vector<std::uint64_t>& keys) {
  if (keys.size() < in.n) keys.resize(in.n);
  for (std::size_t i = 0; i < in.n; ++i) keys[i] = voxel_key(in.ix[i], in.iy[i], in.iz[i]);
}

/// std::sort of the keys, then their run lengths.
class SortGrouping {
 public:
  const char* operator()(const detail::VoxelIndices& in, detail::Occupied& out) {
    voxel_keys(in, keys_);
    std::sort(keys_.begin(), keys_.begin() + static_cast<std::ptrdiff_t>(in.n));
    detail::run_length(keys_.data(), in.n, out);
    return "sort";
  }

 private:
  std::vector<std::uint64_t> keys_;
};

/// Open addressing, linear probing, load <= 1/2, key → count; then std::sort of the distinct keys
/// and a lookup of each one's count.
class HashGrouping {
 public:
  const char* operator()(const detail::VoxelIndices& in, detail::Occupied& out) {
    voxel_keys(in, keys_);
    count(in.n);
    std::vector<std::uint64_t>& occ = out.keys;
    occ.clear();
    for (std::size_t h = 0; h < cap_; ++h)
      if (hash_keys_[h] != kEmpty) occ.push_back(hash_keys_[h]);
    std::sort(occ.begin(), occ.end());
    out.counts.resize(occ.size());
    for (std::size_t j = 0; j < occ.size(); ++j) {
      const std::uint64_t key = occ[j];
      std::size_t h = slot(key);
      while (hash_keys_[h] != key) h = (h + 1) & (cap_ - 1);
      out.counts[j] = hash_counts_[h];
    }
    return "hash";
  }

 private:
  // ~0 marks an empty slot (no real key has all 64 bits set: bit 63 is always 0).
  static constexpr std::uint64_t kEmpty = ~std::uint64_t{0};

  std::size_t slot(std::uint64_t key) const { return static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> shift_); }
  void reset(std::size_t capacity) {
    hash_keys_.assign(capacity, kEmpty);
    hash_counts_.assign(capacity, 0);
    used_ = 0;
  }
  // Every key's count into the table.
  void count(std::size_t n) {
    cap_ = std::max<std::size_t>(hash_keys_.size(), 1024);
    reset(cap_);
    shift_ = 64;
    for (std::size_t b = cap_; b > 1; b >>= 1) --shift_;
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint64_t key = keys_[i];
      std::size_t h = slot(key);
      while (hash_keys_[h] != kEmpty && hash_keys_[h] != key) h = (h + 1) & (cap_ - 1);
      if (hash_keys_[h] == kEmpty) {
        hash_keys_[h] = key;
        if (++used_ * 2 > cap_) {
          // Grow and re-insert everything so far from the key array (counts restart).
          cap_ *= 2;
          --shift_;
          reset(cap_);
          i = static_cast<std::size_t>(-1);
          continue;
        }
      }
      ++hash_counts_[h];
    }
  }

  std::vector<std::uint64_t> keys_, hash_keys_;
  std::vector<std::uint32_t> hash_counts_;
  std::size_t cap_ = 0, used_ = 0;
  int shift_ = 64;
};

/// The grouping of method m: empty (the library's own) for radix.
inline detail::VoxelGrouping voxel_grouping(VoxelMethod m) {
  // std::function copies its target: a shared grouping keeps one set of buffers between runs.
  if (m == VoxelMethod::sort) {
    auto g = std::make_shared<SortGrouping>();
    return [g](const detail::VoxelIndices& in, detail::Occupied& out) { return (*g)(in, out); };
  }
  if (m == VoxelMethod::hash) {
    auto g = std::make_shared<HashGrouping>();
    return [g](const detail::VoxelIndices& in, detail::Occupied& out) { return (*g)(in, out); };
  }
  return {};
}

/// Makes p's CPU runs group their voxels by method m.
inline void use_voxel_method(Pipeline& p, VoxelMethod m) { detail::set_voxel_grouping(p, voxel_grouping(m)); }

}  // namespace gmapp::perception::bench
