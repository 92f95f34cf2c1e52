#include "common/codec/depth_codec.h"

#include <zstd.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <algorithm>
#include <array>
#include <cstring>

namespace hair {
namespace {

constexpr uint8_t kVersion = 3;
// Level 1: negative levels lose a tenth of the ratio here for little speed (depth_codec_bench).
constexpr int kZstdLevel = 1;

// Four independent multiply-xorshift lanes over 64-bit words, folded at the end; for integrity,
// not security.
uint64_t Hash64(const uint8_t* p, size_t bytes, uint64_t seed) {
  uint64_t h[4] = {0x9E3779B97F4A7C15ull ^ seed ^ bytes, 0xC2B2AE3D27D4EB4Full, 0x165667B19E3779F9ull, 0x27D4EB2F165667C5ull};
  size_t i = 0;
  for (; i + 32 <= bytes; i += 32) {
    for (int l = 0; l < 4; ++l) {
      uint64_t w;
      std::memcpy(&w, p + i + 8 * l, 8);
      h[l] = (h[l] ^ w) * 0xff51afd7ed558ccdull;
      h[l] ^= h[l] >> 29;
    }
  }
  uint64_t x = h[0] ^ (h[1] * 3) ^ (h[2] * 5) ^ (h[3] * 7);
  for (; i < bytes; ++i) x = (x ^ p[i]) * 0xc4ceb9fe1a85ec53ull;
  return x ^ (x >> 32);
}

// The pixels' checksum, eight pixels (two 64-bit words) at a time in two multiply-xorshift
// lanes, so that the encoder folds it into its first pass over the frame.
struct PixelHasher {
  uint64_t a = 0x9E3779B97F4A7C15ull, b = 0xC2B2AE3D27D4EB4Full;
  inline void Add8(const uint16_t* q) {
    uint64_t w[2];
    std::memcpy(w, q, 16);
    a = (a ^ w[0]) * 0xff51afd7ed558ccdull;
    a ^= a >> 29;
    b = (b ^ w[1]) * 0xc4ceb9fe1a85ec53ull;
    b ^= b >> 31;
  }
  uint64_t Finish(const uint16_t* tail, size_t n_tail, size_t n) const {
    uint64_t x = a ^ (b * 3) ^ (n * 0x165667B19E3779F9ull);
    for (size_t i = 0; i < n_tail; ++i) x = (x ^ tail[i]) * 0xc4ceb9fe1a85ec53ull;
    return x ^ (x >> 32);
  }
};

uint64_t PixelChecksum(const uint16_t* p, size_t n) {
  PixelHasher h;
  for (size_t j = 0; j < n / 8; ++j) h.Add8(p + 8 * j);
  return h.Finish(p + n / 8 * 8, n % 8, n);
}

inline uint32_t ZigZag(int32_t r) { return (uint32_t(r) << 1) ^ uint32_t(r >> 31); }
inline int32_t UnZigZag(uint32_t z) { return int32_t(z >> 1) ^ -int32_t(z & 1); }

constexpr uint8_t kFlagRanked = 1;
// Residual codes: 2 bits per valid pixel, 0..2 for zigzagged residuals 0..2 and 3 for "more":
// then a 4-bit overflow holds residual - 3 for 3..17, or 15 for "escape": the full symbol, 16 bits.
constexpr uint32_t kMoreCode = 3, kOverflowBase = 3, kEscapeNibble = 15;

// Section order in the stream, and in the header's size fields.
enum Section { kMask, kCodes, kOverflow, kEscape, kAlphabet, kSections };
constexpr const char* kSectionName[kSections] = {"hole mask", "residual", "overflow", "escape", "alphabet"};

struct Header {
  uint8_t flags = 0;
  uint16_t width = 0, height = 0;
  uint32_t section_bytes[kSections] = {};  // compressed
  uint32_t valid = 0, overflows = 0, escapes = 0, alphabet = 0;
  uint64_t checksum = 0;
};

// The fuzz build (tests/fuzz) skips the two checksums so that its mutations reach the sections.
#ifdef FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION
constexpr bool kFuzzing = true;
#else
constexpr bool kFuzzing = false;
#endif
// "HRDC", u8 version, u8 flags, u16 width, u16 height, u16 0, five u32 section sizes, four u32
// counts, the pixel checksum and the stream checksum.
constexpr size_t kFieldsAt = 12, kChecksumAt = 48, kStreamChecksumAt = 56, kHeaderBytes = 64;
static_assert(kHeaderBytes == kDepthCodecHeaderBytes);

void WriteHeader(const Header& h, uint8_t* p) {
  std::memset(p, 0, kHeaderBytes);
  std::memcpy(p, "HRDC", 4);
  p[4] = kVersion;
  p[5] = h.flags;
  std::memcpy(p + 6, &h.width, 2);
  std::memcpy(p + 8, &h.height, 2);
  uint32_t f[9];
  std::copy(h.section_bytes, h.section_bytes + kSections, f);
  f[5] = h.valid;
  f[6] = h.overflows;
  f[7] = h.escapes;
  f[8] = h.alphabet;
  std::memcpy(p + kFieldsAt, f, sizeof f);
  std::memcpy(p + kChecksumAt, &h.checksum, 8);
}

Header ReadHeader(const uint8_t* p) {
  Header h;
  h.flags = p[5];
  std::memcpy(&h.width, p + 6, 2);
  std::memcpy(&h.height, p + 8, 2);
  uint32_t f[9];
  std::memcpy(f, p + kFieldsAt, sizeof f);
  std::copy(f, f + kSections, h.section_bytes);
  h.valid = f[5];
  h.overflows = f[6];
  h.escapes = f[7];
  h.alphabet = f[8];
  std::memcpy(&h.checksum, p + kChecksumAt, 8);
  return h;
}

// Every byte of the stream except the field that holds this hash.
uint64_t StreamChecksum(std::span<const uint8_t> s) {
  return Hash64(s.data(), kStreamChecksumAt, 2) ^ (Hash64(s.data() + kHeaderBytes, s.size() - kHeaderBytes, 3) * 0x9E3779B97F4A7C15ull);
}

// Bits set in each mask byte.
constexpr auto kBitsSet = [] {
  std::array<uint8_t, 256> t{};
  for (int i = 0; i < 256; ++i) t[size_t(i)] = uint8_t(__builtin_popcount(unsigned(i)));
  return t;
}();

// Worker buffers reused across calls on the same thread.
struct Scratch {
  std::vector<uint8_t> section[kSections];
  std::vector<uint8_t> residual, overflow, present;
  std::vector<uint16_t> rank_of, value_of, column;
  ZSTD_CCtx* cctx = nullptr;
  ZSTD_DCtx* dctx = nullptr;
  ~Scratch() {
    ZSTD_freeCCtx(cctx);
    ZSTD_freeDCtx(dctx);
  }
};
Scratch& ThreadScratch() {
  thread_local Scratch s;
  if (!s.cctx) {
    s.cctx = ZSTD_createCCtx();
    ZSTD_CCtx_setParameter(s.cctx, ZSTD_c_compressionLevel, kZstdLevel);
    ZSTD_CCtx_setParameter(s.cctx, ZSTD_c_checksumFlag, 0);
    ZSTD_CCtx_setParameter(s.cctx, ZSTD_c_contentSizeFlag, 1);
  }
  if (!s.dctx) s.dctx = ZSTD_createDCtx();
  return s;
}

size_t Compress(Scratch& s, const std::vector<uint8_t>& in, std::vector<uint8_t>* out) {
  size_t at = out->size();
  out->resize(at + ZSTD_compressBound(in.size()));
  size_t n = ZSTD_compress2(s.cctx, out->data() + at, out->size() - at, in.data(), in.size());
  HAIR_CHECK(!ZSTD_isError(n));
  out->resize(at + n);
  return n;
}

// Decompresses a section into exactly `expect` bytes, or at most `expect` when exact is false.
Result<size_t> Decompress(Scratch& s, const uint8_t* in, size_t n, size_t expect, bool exact, Section which) {
  std::vector<uint8_t>& out = s.section[which];
  out.resize(expect);
  size_t got = ZSTD_decompressDCtx(s.dctx, out.data(), expect, in, n);
  if (ZSTD_isError(got))
    return DataLoss(std::string("depth stream: ") + kSectionName[which] + " section is corrupt (" + ZSTD_getErrorName(got) + ")");
  if (exact && got != expect)
    return DataLoss(std::string("depth stream: ") + kSectionName[which] + " section holds " + std::to_string(got) + " bytes, expected " +
                    std::to_string(expect));
  return got;
}

void PutVarint(uint32_t v, std::vector<uint8_t>* out) {
  while (v >= 128) {
    out->push_back(uint8_t(v | 128));
    v >>= 7;
  }
  out->push_back(uint8_t(v));
}

// Packs values below 2^bits, 8/bits to a byte, low bits first.
void Pack(const uint8_t* in, size_t n, int bits, std::vector<uint8_t>* out) {
  const size_t per = size_t(8 / bits);
  out->assign((n + per - 1) / per, 0);
  uint8_t* o = out->data();
  size_t i = 0;
  if (bits == 2) {
    for (; i + 4 <= n; i += 4) o[i / 4] = uint8_t(in[i] | (in[i + 1] << 2) | (in[i + 2] << 4) | (in[i + 3] << 6));
  } else {
    for (; i + 2 <= n; i += 2) o[i / 2] = uint8_t(in[i] | (in[i + 1] << 4));
  }
  for (; i < n; ++i) o[i / per] |= uint8_t(in[i] << (bits * (i % per)));
}

void Unpack(const uint8_t* in, size_t n, int bits, uint8_t* out) {
  const size_t per = size_t(8 / bits);
  const uint8_t m = uint8_t((1u << bits) - 1);
  size_t i = 0;
  if (bits == 2) {
    for (; i + 4 <= n; i += 4) {
      const uint8_t b = in[i / 4];
      out[i] = b & 3;
      out[i + 1] = (b >> 2) & 3;
      out[i + 2] = (b >> 4) & 3;
      out[i + 3] = b >> 6;
    }
  } else {
    for (; i + 2 <= n; i += 2) {
      out[i] = in[i / 2] & 15;
      out[i + 1] = in[i / 2] >> 4;
    }
  }
  for (; i < n; ++i) out[i] = (in[i / per] >> (bits * (i % per))) & m;
}

// Decodes one valid pixel at a time: its code, overflow or escape against its column's last
// symbol. The caller checks that a code is left before each call.
struct PixelDecoder {
  const uint8_t* codes;
  const uint8_t* overflow;
  const uint8_t* escape;
  uint16_t* col;
  const uint16_t* value_of;
  uint32_t overflows, escapes, symbols;
  size_t ci = 0, oi = 0, ei = 0;
  [[gnu::always_inline]] inline bool Next(uint16_t* row, int u) {
    uint32_t z = codes[ci++];
    uint32_t c;
    if (z == kMoreCode) {
      if (oi == overflows) return false;
      const uint32_t o = overflow[oi++];
      if (o == kEscapeNibble) [[unlikely]] {
        if (ei == escapes) return false;
        c = uint32_t(escape[2 * ei]) | (uint32_t(escape[2 * ei + 1]) << 8);
        ++ei;
        goto have_symbol;
      }
      z = o + kOverflowBase;
    }
    c = uint32_t(int32_t(col[u]) + UnZigZag(z));
  have_symbol:
    if (c >= symbols) [[unlikely]]
      return false;
    row[u] = value_of[c];
    col[u] = uint16_t(c);
    return true;
  }
};

}  // namespace

std::vector<uint8_t> EncodeDepthLossless(const DepthImage& d) {
  HAIR_CHECK(d.width > 0 && d.height > 0 && d.width <= 65535 && d.height <= 65535);
  Scratch& s = ThreadScratch();
  const int W = d.width, H = d.height;
  const size_t n = size_t(W) * H;
  const uint16_t* px = d.data.data();
  Header h;
  h.width = uint16_t(W);
  h.height = uint16_t(H);

  // One pass for the hole mask (eight pixels to a byte) and the set of values present.
  std::vector<uint8_t>& mask = s.section[kMask];
  mask.assign((n + 7) / 8, 0);
  s.present.assign(65536, 0);
  uint8_t* present = s.present.data();
  uint8_t* mask_out = mask.data();
  size_t valid = 0;
  PixelHasher hasher;
  for (size_t j = 0; j < n / 8; ++j) {
    const uint16_t* q = px + 8 * j;
    hasher.Add8(q);
#if defined(__SSE2__)
    // The eight "is a hole" lanes packed to bytes, their top bits gathered, and inverted.
    const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(q));
    const __m128i holes = _mm_cmpeq_epi16(v, _mm_setzero_si128());
    const uint8_t b = uint8_t(~_mm_movemask_epi8(_mm_packs_epi16(holes, holes)));
#else
    uint8_t b = 0;
    for (int t = 0; t < 8; ++t) b |= uint8_t((q[t] != 0) << t);
#endif
    for (int t = 0; t < 8; ++t) present[q[t]] = 1;
    mask_out[j] = b;
    valid += kBitsSet[b];
  }
  for (size_t i = n / 8 * 8; i < n; ++i) {
    mask_out[i >> 3] |= uint8_t((px[i] != 0) << (i & 7));
    present[px[i]] = 1;
    valid += px[i] != 0;
  }
  present[0] = 0;

  // Kinect depth takes few distinct values (disparity is quantised: about 300 in a real frame),
  // so coding each value's rank among the frame's values shrinks the residuals about threefold.
  // The sorted values travel as varint gaps. Frames with many distinct values code values directly.
  s.rank_of.resize(65536);
  uint16_t* rank = s.rank_of.data();
  uint32_t alphabet = 0;
  for (int v = 1; v < 65536; ++v) alphabet += present[v];
  const bool ranked = alphabet > 0 && alphabet <= valid / 4;
  std::vector<uint8_t>& alpha = s.section[kAlphabet];
  alpha.clear();
  if (ranked) {
    uint32_t r = 0, prev = 0;
    for (uint32_t v = 1; v < 65536; ++v) {
      if (!present[v]) continue;
      rank[v] = uint16_t(r++);
      PutVarint(v - prev, &alpha);
      prev = v;
    }
    h.flags |= kFlagRanked;
    h.alphabet = alphabet;
  } else {
    for (uint32_t v = 0; v < 65536; ++v) rank[v] = uint16_t(v);
  }

  // Each valid pixel against the last valid pixel above it (its column's history), as a zigzagged
  // residual in a 2-bit code, with overflows and escapes for the rare large ones. Both sides keep
  // the same column state, so prediction needs no side information, and the pixels of a row do
  // not depend on each other. Row 0 predicts from the last valid pixel to its left.
  s.residual.resize(valid);
  s.overflow.clear();
  std::vector<uint8_t>& escape = s.section[kEscape];
  escape.clear();
  s.column.assign(size_t(W), 0);
  uint16_t* col = s.column.data();
  uint8_t* res = s.residual.data();
  size_t k = 0;
  uint16_t left = 0;
  for (int u = 0; u < W; ++u) {
    col[u] = left;
    if (px[u]) left = rank[px[u]];
  }
  auto code = [&](uint16_t x, int u) {
    const uint16_t c = rank[x];
    const uint32_t z = ZigZag(int32_t(c) - int32_t(col[u]));
    col[u] = c;
    if (z < kMoreCode) [[likely]] {
      res[k++] = uint8_t(z);
      return;
    }
    res[k++] = uint8_t(kMoreCode);
    if (z - kOverflowBase < kEscapeNibble) {
      s.overflow.push_back(uint8_t(z - kOverflowBase));
    } else {
      s.overflow.push_back(uint8_t(kEscapeNibble));
      escape.push_back(uint8_t(c));
      escape.push_back(uint8_t(c >> 8));
    }
  };
  for (int v = 0; v < H; ++v) {
    const uint16_t* row = px + size_t(v) * W;
    if (W % 8 == 0) {
      // Rows start on a mask byte: eight valid pixels in a row need no test each.
      const uint8_t* mrow = mask_out + size_t(v) * W / 8;
      for (int u0 = 0; u0 < W; u0 += 8) {
        const uint8_t m = mrow[u0 / 8];
        if (m == 0xFF) {
          for (int t = 0; t < 8; ++t) code(row[u0 + t], u0 + t);
        } else if (m) {
          for (int t = 0; t < 8; ++t)
            if (row[u0 + t]) code(row[u0 + t], u0 + t);
        }
      }
      continue;
    }
    for (int u = 0; u < W; ++u)
      if (row[u]) code(row[u], u);
  }
  Pack(res, valid, 2, &s.section[kCodes]);
  Pack(s.overflow.data(), s.overflow.size(), 4, &s.section[kOverflow]);

  h.valid = uint32_t(valid);
  h.overflows = uint32_t(s.overflow.size());
  h.escapes = uint32_t(escape.size() / 2);
  h.checksum = hasher.Finish(px + n / 8 * 8, n % 8, n);
  std::vector<uint8_t> out;
  out.reserve(kHeaderBytes + ZSTD_compressBound(mask.size()) + ZSTD_compressBound(s.section[kCodes].size()) + 4096);
  out.resize(kHeaderBytes);
  for (int i = 0; i < kSections; ++i) h.section_bytes[i] = uint32_t(Compress(s, s.section[i], &out));
  WriteHeader(h, out.data());
  uint64_t stream = StreamChecksum(out);
  std::memcpy(out.data() + kStreamChecksumAt, &stream, 8);
  return out;
}

Result<DepthImage> DecodeDepthLossless(std::span<const uint8_t> in, double unit_m) {
  if (in.size() < kHeaderBytes)
    return DataLoss("depth stream: " + std::to_string(in.size()) + " bytes is shorter than its " + std::to_string(kHeaderBytes) + "-byte header");
  if (std::memcmp(in.data(), "HRDC", 4) != 0) return DataLoss("depth stream: bad magic; not a hair-rig depth stream");
  if (in[4] != kVersion) return DataLoss("depth stream: version " + std::to_string(in[4]) + ", this build reads " + std::to_string(kVersion));
  if ((in[5] & ~kFlagRanked) != 0 || in[10] != 0 || in[11] != 0) return DataLoss("depth stream: reserved header bits are not zero");
  uint64_t stream;
  std::memcpy(&stream, in.data() + kStreamChecksumAt, 8);
  if (StreamChecksum(in) != stream && !kFuzzing) return DataLoss("depth stream: stream checksum mismatch; the bytes were corrupted or cut");
  const Header h = ReadHeader(in.data());
  const bool ranked = h.flags & kFlagRanked;
  const size_t n = size_t(h.width) * h.height;
  if (n == 0) return DataLoss("depth stream: zero width or height");
  uint64_t body = 0;
  for (uint32_t b : h.section_bytes) body += b;
  if (body != in.size() - kHeaderBytes)
    return DataLoss("depth stream: header promises " + std::to_string(body) + " bytes after it, " + std::to_string(in.size() - kHeaderBytes) +
                    " arrived" + (body > in.size() - kHeaderBytes ? " (truncated)" : ""));
  if (h.valid > n || h.overflows > h.valid || h.escapes > h.overflows || h.alphabet > 65535 || (ranked && h.valid > 0 && h.alphabet == 0) ||
      (!ranked && h.alphabet != 0))
    return DataLoss("depth stream: pixel counts in the header are impossible");
  Scratch& s = ThreadScratch();
  const size_t expect[kSections] = {(n + 7) / 8, (size_t(h.valid) + 3) / 4, (size_t(h.overflows) + 1) / 2, size_t(h.escapes) * 2,
                                    size_t(h.alphabet) * 3};
  const uint8_t* p = in.data() + kHeaderBytes;
  size_t alphabet_bytes = 0;
  for (int i = 0; i < kSections; ++i) {
    // The alphabet's byte size is not in the header: decompress into its bound and read it all.
    HAIR_ASSIGN_OR_RETURN(size_t got, Decompress(s, p, h.section_bytes[i], expect[i], i != kAlphabet, Section(i)));
    if (i == kAlphabet) alphabet_bytes = got;
    p += h.section_bytes[i];
  }

  // Symbol -> depth value (the identity for a stream that codes values directly).
  uint32_t symbols = 65536;
  s.value_of.resize(65536);
  if (ranked) {
    symbols = h.alphabet;
    const std::vector<uint8_t>& alpha = s.section[kAlphabet];
    size_t at = 0;
    uint32_t value = 0;
    for (uint32_t r = 0; r < symbols; ++r) {
      uint32_t gap = 0;
      for (int shift = 0;; shift += 7) {
        if (at == alphabet_bytes || shift > 14) return DataLoss("depth stream: the alphabet section is cut or malformed");
        uint8_t b = alpha[at++];
        gap |= uint32_t(b & 127) << shift;
        if (!(b & 128)) break;
      }
      value += gap;
      if (gap == 0 || value > 65535) return DataLoss("depth stream: the alphabet's values are not increasing depths");
      s.value_of[r] = uint16_t(value);
    }
    if (at != alphabet_bytes) return DataLoss("depth stream: the alphabet section is longer than its values");
  } else {
    if (alphabet_bytes != 0) return DataLoss("depth stream: an alphabet in a stream that codes values directly");
    for (uint32_t v = 0; v < 65536; ++v) s.value_of[v] = uint16_t(v);
  }

  s.residual.resize(h.valid);
  Unpack(s.section[kCodes].data(), h.valid, 2, s.residual.data());
  s.overflow.resize(h.overflows);
  Unpack(s.section[kOverflow].data(), h.overflows, 4, s.overflow.data());

  DepthImage d(h.width, h.height, unit_m);
  const int W = h.width, H = h.height;
  s.column.assign(size_t(W), 0);
  const uint8_t* mask = s.section[kMask].data();
  PixelDecoder pd{
      s.residual.data(), s.overflow.data(), s.section[kEscape].data(), s.column.data(), s.value_of.data(), h.overflows, h.escapes, symbols};
  uint16_t* col = s.column.data();
  auto corrupt = [&](int v) { return DataLoss("depth stream: corrupt residual, overflow or escape in row " + std::to_string(v)); };
  auto short_codes = [] { return DataLoss("depth stream: the hole mask has more valid pixels than the residuals"); };
  for (int v = 0; v < H; ++v) {
    uint16_t* row = &d.data[size_t(v) * W];
    const size_t base = size_t(v) * W;
    if (v > 0 && W % 8 == 0) {
      // Rows start on a mask byte: eight pixels at a time, skipping holes a byte at a time.
      for (int u0 = 0; u0 < W; u0 += 8) {
        const uint8_t m = mask[(base + size_t(u0)) >> 3];
        if (m == 0) continue;
        if (pd.ci + kBitsSet[m] > h.valid) return short_codes();
        if (m == 0xFF) {
          for (int t = 0; t < 8; ++t)
            if (!pd.Next(row, u0 + t)) return corrupt(v);
        } else {
          for (int t = 0; t < 8; ++t)
            if ((m >> t) & 1 && !pd.Next(row, u0 + t)) return corrupt(v);
        }
      }
      continue;
    }
    uint16_t left = 0;
    for (int u = 0; u < W; ++u) {
      const size_t i = base + size_t(u);
      if (v == 0) col[u] = left;
      if (!((mask[i >> 3] >> (i & 7)) & 1)) continue;
      if (pd.ci == h.valid) return short_codes();
      if (!pd.Next(row, u)) return corrupt(v);
      left = col[u];
    }
  }
  if (pd.ci != h.valid || pd.oi != h.overflows || pd.ei != h.escapes)
    return DataLoss("depth stream: the hole mask, the residuals and the escapes disagree");
  if (PixelChecksum(d.data.data(), n) != h.checksum && !kFuzzing) return DataLoss("depth stream: checksum mismatch; the stream is corrupted");
  return d;
}

}  // namespace hair
