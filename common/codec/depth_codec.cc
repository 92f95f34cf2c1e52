#include "common/codec/depth_codec.h"

#include <algorithm>
#include <cstring>

namespace hair {
namespace {

constexpr uint8_t kVersion = 1;
// A Rice quotient at or past this is an escape: the value follows in raw bits.
constexpr uint32_t kEscapeQuotient = 24;
constexpr int kActivityContexts = 8;

uint64_t PixelChecksum(const uint16_t* p, size_t n) {
  // 64-bit multiply-rotate hash over the pixels; for integrity, not security.
  uint64_t h = 0x9E3779B97F4A7C15ull ^ n;
  size_t i = 0;
  for (; i + 4 <= n; i += 4) {
    uint64_t w;
    std::memcpy(&w, p + i, 8);
    h = (h ^ w) * 0xff51afd7ed558ccdull;
    h ^= h >> 29;
  }
  for (; i < n; ++i) h = (h ^ p[i]) * 0xc4ceb9fe1a85ec53ull;
  return h ^ (h >> 32);
}

class BitWriter {
 public:
  // Writes into a buffer the caller sized for the worst case (see kWorstBitsPerPixel).
  explicit BitWriter(uint8_t* out) : out_(out), p_(out) {}
  void Put(uint32_t value, int nbits) {  // nbits <= 32
    acc_ = (acc_ << nbits) | (uint64_t(value) & ((uint64_t(1) << nbits) - 1));
    bits_ += nbits;
    if (bits_ >= 32) {
      bits_ -= 32;
      uint32_t w = __builtin_bswap32(uint32_t(acc_ >> bits_));
      std::memcpy(p_, &w, 4);
      p_ += 4;
    }
  }
  // q zeros, then a one.
  void Unary(uint32_t q) {
    while (q >= 31) {
      Put(0, 31);
      q -= 31;
    }
    Put(1, int(q) + 1);
  }
  size_t Flush() {
    while (bits_ > 0) {
      int n = std::min(bits_, 8);
      *p_++ = uint8_t((acc_ >> (bits_ - n)) << (8 - n));
      bits_ -= n;
    }
    return size_t(p_ - out_);
  }

 private:
  uint8_t* out_;
  uint8_t* p_;
  uint64_t acc_ = 0;
  int bits_ = 0;
};

class BitReader {
 public:
  BitReader(const uint8_t* p, size_t n) : p_(p), n_(n) { Refill(); }
  uint32_t Get(int nbits) {
    if (nbits == 0) return 0;
    if (avail_ < nbits) Refill();
    if (avail_ < nbits) { overrun_ = true; return 0; }
    uint32_t v = uint32_t(buf_ >> (64 - nbits));
    buf_ <<= nbits;
    avail_ -= nbits;
    return v;
  }
  // Counts zeros up to the next one and consumes both; gives up past `limit` zeros.
  uint32_t Unary(uint32_t limit) {
    uint32_t q = 0;
    while (true) {
      if (avail_ < 32) Refill();
      if (avail_ == 0) { overrun_ = true; return limit; }
      int lz = buf_ == 0 ? 64 : __builtin_clzll(buf_);
      if (lz < avail_) {
        q += uint32_t(lz);
        buf_ = lz == 63 ? 0 : buf_ << (lz + 1);
        avail_ -= lz + 1;
        return q;
      }
      q += uint32_t(avail_);
      buf_ = 0;
      avail_ = 0;
      if (q > limit) { overrun_ = true; return limit; }
    }
  }
  bool overrun() const { return overrun_; }
  // True when every byte was read and the bits left over are the writer's zero padding.
  bool AtZeroPaddedEnd() const { return pos_ == n_ && avail_ < 8 && buf_ == 0; }
  // Bytes not yet consumed, counting partial bytes as consumed.
  size_t consumed_bytes() const { return pos_ - size_t(avail_ / 8); }

 private:
  void Refill() {
    if (avail_ <= 32 && pos_ + 4 <= n_) {
      uint32_t w;
      std::memcpy(&w, p_ + pos_, 4);
      buf_ |= uint64_t(__builtin_bswap32(w)) << (32 - avail_);
      avail_ += 32;
      pos_ += 4;
    }
    while (avail_ <= 56 && pos_ < n_) {
      buf_ |= uint64_t(p_[pos_++]) << (56 - avail_);
      avail_ += 8;
    }
  }
  const uint8_t* p_;
  size_t n_, pos_ = 0;
  uint64_t buf_ = 0;
  int avail_ = 0;
  bool overrun_ = false;
};

// Adaptive Golomb-Rice parameter from a running mean (JPEG-LS's A/N counters).
struct RiceContext {
  uint32_t a = 4, n = 1;
  int k = 2;
  int K() const { return k; }
  void Update(uint32_t value) {
    a += value;
    if (++n >= 64) {
      a >>= 1;
      n >>= 1;
    }
    // The smallest k with n * 2^k >= a.
    int kk = 0;
    while ((n << kk) < a && kk < 16) ++kk;
    k = kk;
  }
};

inline void PutRice(BitWriter& w, RiceContext& ctx, uint32_t value) {
  int k = ctx.K();
  uint32_t q = value >> k;
  if (q >= kEscapeQuotient) {
    w.Unary(kEscapeQuotient);
    w.Put(value, 17);
  } else {
    w.Unary(q);
    w.Put(value & ((1u << k) - 1), k);
  }
  ctx.Update(value);
}

inline uint32_t GetRice(BitReader& r, RiceContext& ctx) {
  int k = ctx.K();
  uint32_t q = r.Unary(kEscapeQuotient);
  uint32_t value = q >= kEscapeQuotient ? r.Get(17) : (q << k) | r.Get(k);
  ctx.Update(value);
  return value;
}

inline uint32_t ZigZag(int32_t r) { return (uint32_t(r) << 1) ^ uint32_t(r >> 31); }
inline int32_t UnZigZag(uint32_t z) { return int32_t(z >> 1) ^ -int32_t(z & 1); }

inline int ActivityContext(int g) {
  if (g == 0) return 0;
  if (g <= 1) return 1;
  if (g <= 2) return 2;
  if (g <= 4) return 3;
  if (g <= 8) return 4;
  if (g <= 16) return 5;
  if (g <= 48) return 6;
  return 7;
}

inline int Med(int a, int b, int c) {
  int mx = std::max(a, b), mn = std::min(a, b);
  if (c >= mx) return mn;
  if (c <= mn) return mx;
  return a + b - c;
}

// The state both sides keep: contexts and the hole-aware neighbourhood.
struct CoderState {
  RiceContext valid_run, hole_run, run_length, run_break;
  RiceContext residual[kActivityContexts];
};

// Neighbours of (u, v) with holes filled from the nearest valid pixel to the left, then above.
struct Neighbours {
  int a, b, c;
};
inline Neighbours Around(const uint16_t* row, const uint16_t* above, int u, int last_valid_left) {
  int a = u > 0 && row[u - 1] ? row[u - 1] : last_valid_left;
  int b = above && above[u] ? above[u] : a;
  int c = above && u > 0 && above[u - 1] ? above[u - 1] : b;
  if (a == 0) a = b;
  if (c == 0) c = b;
  return {a, b, c};
}

}  // namespace

std::vector<uint8_t> EncodeDepthLossless(const DepthImage& d) {
  HAIR_CHECK(d.width > 0 && d.height > 0 && d.width <= 65535 && d.height <= 65535);
  // Worst case: every pixel an escape (25 + 17 bits) and every row two run codes per pixel.
  std::vector<uint8_t> out(kDepthCodecHeaderBytes + d.data.size() * 16 + 64, 0);
  BitWriter w(out.data() + kDepthCodecHeaderBytes);
  CoderState st;
  int last = 0;  // the last valid value coded, for rows that start with no neighbour
  for (int v = 0; v < d.height; ++v) {
    const uint16_t* row = &d.data[size_t(v) * d.width];
    const uint16_t* above = v > 0 ? row - d.width : nullptr;
    // Holes: alternating run lengths, valid first.
    for (int u = 0; u < d.width;) {
      int s = u;
      while (u < d.width && row[u]) ++u;
      PutRice(w, st.valid_run, uint32_t(u - s));
      if (u == d.width) break;
      s = u;
      while (u < d.width && !row[u]) ++u;
      PutRice(w, st.hole_run, uint32_t(u - s - 1));
    }
    int left = last;
    for (int u = 0; u < d.width; ++u) {
      if (!row[u]) continue;
      Neighbours n = Around(row, above, u, left);
      int g = std::abs(n.a - n.c) + std::abs(n.b - n.c);
      if (g == 0) {
        // Run mode: how many of the next valid pixels of this row equal a; the valid pixel that
        // breaks the run is coded against a.
        uint32_t run = 0;
        int x = u;
        while (x < d.width && (!row[x] || row[x] == n.a)) {
          if (row[x]) ++run;
          ++x;
        }
        PutRice(w, st.run_length, run);
        if (run > 0) left = n.a;
        if (x >= d.width) break;
        PutRice(w, st.run_break, ZigZag(int(row[x]) - n.a));
        left = row[x];
        u = x;
        continue;
      }
      int pred = Med(n.a, n.b, n.c);
      PutRice(w, st.residual[ActivityContext(g)], ZigZag(int(row[u]) - pred));
      left = row[u];
    }
    for (int u = d.width - 1; u >= 0; --u)
      if (row[u]) { last = row[u]; break; }
  }
  out.resize(kDepthCodecHeaderBytes + w.Flush());
  uint32_t payload = uint32_t(out.size() - kDepthCodecHeaderBytes);
  uint64_t sum = PixelChecksum(d.data.data(), d.data.size());
  uint8_t* h = out.data();
  std::memcpy(h, "HRDC", 4);
  h[4] = kVersion;
  uint16_t wd = uint16_t(d.width), ht = uint16_t(d.height);
  std::memcpy(h + 6, &wd, 2);
  std::memcpy(h + 8, &ht, 2);
  std::memcpy(h + 12, &payload, 4);
  std::memcpy(h + 16, &sum, 8);
  return out;
}

Result<DepthImage> DecodeDepthLossless(std::span<const uint8_t> s, double unit_m) {
  if (s.size() < kDepthCodecHeaderBytes)
    return DataLoss("depth stream: " + std::to_string(s.size()) + " bytes is shorter than its 24-byte header");
  if (std::memcmp(s.data(), "HRDC", 4) != 0) return DataLoss("depth stream: bad magic; not a hair-rig depth stream");
  if (s[4] != kVersion) return DataLoss("depth stream: version " + std::to_string(s[4]) + ", this build reads 1");
  if (s[5] != 0 || s[10] != 0 || s[11] != 0) return DataLoss("depth stream: reserved header bytes are not zero");
  uint16_t wd, ht;
  uint32_t payload;
  uint64_t sum;
  std::memcpy(&wd, s.data() + 6, 2);
  std::memcpy(&ht, s.data() + 8, 2);
  std::memcpy(&payload, s.data() + 12, 4);
  std::memcpy(&sum, s.data() + 16, 8);
  if (wd == 0 || ht == 0) return DataLoss("depth stream: zero width or height");
  if (size_t(payload) != s.size() - kDepthCodecHeaderBytes)
    return DataLoss("depth stream: header says " + std::to_string(payload) + " payload bytes, " +
                    std::to_string(s.size() - kDepthCodecHeaderBytes) + " arrived" + (payload > s.size() - kDepthCodecHeaderBytes ? " (truncated)" : ""));
  DepthImage d(wd, ht, unit_m);
  BitReader r(s.data() + kDepthCodecHeaderBytes, payload);
  CoderState st;
  int last = 0;
  for (int v = 0; v < d.height; ++v) {
    uint16_t* row = &d.data[size_t(v) * d.width];
    const uint16_t* above = v > 0 ? row - d.width : nullptr;
    // Mark valid pixels with a placeholder, holes stay 0.
    for (int u = 0; u < d.width;) {
      uint32_t n = GetRice(r, st.valid_run);
      if (n > uint32_t(d.width - u)) return DataLoss("depth stream: corrupt hole runs in row " + std::to_string(v));
      for (uint32_t i = 0; i < n; ++i) row[u++] = 1;
      if (u == d.width) break;
      uint32_t h = GetRice(r, st.hole_run) + 1;
      if (h > uint32_t(d.width - u)) return DataLoss("depth stream: corrupt hole runs in row " + std::to_string(v));
      u += int(h);
      if (r.overrun()) break;
    }
    if (r.overrun()) return DataLoss("depth stream: ends early, in row " + std::to_string(v) + " of " + std::to_string(d.height));
    int left = last;
    for (int u = 0; u < d.width; ++u) {
      if (!row[u]) continue;
      Neighbours n = Around(row, above, u, left);
      int g = std::abs(n.a - n.c) + std::abs(n.b - n.c);
      int value;
      if (g == 0) {
        uint32_t run = GetRice(r, st.run_length);
        int x = u;
        for (uint32_t seen = 0; seen < run; ++x) {
          if (x >= d.width) return DataLoss("depth stream: corrupt run in row " + std::to_string(v));
          if (row[x]) {
            row[x] = uint16_t(n.a);
            ++seen;
          }
        }
        while (x < d.width && !row[x]) ++x;
        if (run > 0) left = n.a;
        if (x >= d.width) break;
        u = x;
        value = n.a + UnZigZag(GetRice(r, st.run_break));
      } else {
        value = Med(n.a, n.b, n.c) + UnZigZag(GetRice(r, st.residual[ActivityContext(g)]));
      }
      if (value <= 0 || value > 65535) return DataLoss("depth stream: corrupt residual in row " + std::to_string(v));
      row[u] = uint16_t(value);
      left = value;
    }
    if (r.overrun()) return DataLoss("depth stream: ends early, in row " + std::to_string(v) + " of " + std::to_string(d.height));
    for (int u = d.width - 1; u >= 0; --u)
      if (row[u]) { last = row[u]; break; }
  }
  if (!r.AtZeroPaddedEnd()) return DataLoss("depth stream: bytes left over after the last row");
  if (PixelChecksum(d.data.data(), d.data.size()) != sum) return DataLoss("depth stream: checksum mismatch; the stream is corrupted");
  return d;
}

}  // namespace hair
