#include "common/codec/depth_codec.h"

#include <zstd.h>

#include <algorithm>
#include <cstring>

namespace hair {
namespace {

constexpr uint8_t kVersion = 2;
constexpr uint8_t kEscape = 255;
// Level 1: faster levels lose ratio here and gain no speed (measured in depth_codec_bench).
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

uint64_t PixelChecksum(const uint16_t* p, size_t n) { return Hash64(reinterpret_cast<const uint8_t*>(p), 2 * n, 1); }

// Every byte of the stream except the field that holds this hash.
uint64_t StreamChecksum(std::span<const uint8_t> s) {
  return Hash64(s.data(), 40, 2) ^ (Hash64(s.data() + 48, s.size() - 48, 3) * 0x9E3779B97F4A7C15ull);
}

inline uint32_t ZigZag(int32_t r) { return (uint32_t(r) << 1) ^ uint32_t(r >> 31); }
inline int32_t UnZigZag(uint32_t z) { return int32_t(z >> 1) ^ -int32_t(z & 1); }

struct Header {
  uint16_t width = 0, height = 0;
  uint32_t mask_bytes = 0, residual_bytes = 0, escape_bytes = 0;  // compressed sizes
  uint32_t valid = 0, escapes = 0;                                // counts
  uint64_t checksum = 0;
};

// "HRDC", u8 version, u8 0, u16 width, u16 height, u16 0, the five u32 fields, the pixel checksum
// and the stream checksum.
constexpr size_t kHeaderBytes = 12 + 5 * 4 + 8 + 8;
static_assert(kHeaderBytes == kDepthCodecHeaderBytes);

void WriteHeader(const Header& h, uint8_t* p) {
  std::memset(p, 0, kHeaderBytes);
  std::memcpy(p, "HRDC", 4);
  p[4] = kVersion;
  std::memcpy(p + 6, &h.width, 2);
  std::memcpy(p + 8, &h.height, 2);
  uint32_t f[5] = {h.mask_bytes, h.residual_bytes, h.escape_bytes, h.valid, h.escapes};
  std::memcpy(p + 12, f, 20);
  std::memcpy(p + 32, &h.checksum, 8);
}

// Column predictor state: the last valid value seen in each column, filled from the left on row 0.
// Both sides update it identically, so prediction needs no side information.
struct Predictor {
  std::vector<uint16_t> column;
  explicit Predictor(int w) : column(size_t(w), 0) {}
};

// Worker buffers reused across calls on the same thread.
struct Scratch {
  std::vector<uint8_t> mask, residual, escape, packed;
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

Status Decompress(Scratch& s, const uint8_t* in, size_t n, size_t expect, std::vector<uint8_t>* out, const char* what) {
  out->resize(expect);
  size_t got = ZSTD_decompressDCtx(s.dctx, out->data(), expect, in, n);
  if (ZSTD_isError(got)) return DataLoss(std::string("depth stream: ") + what + " section is corrupt (" + ZSTD_getErrorName(got) + ")");
  if (got != expect)
    return DataLoss(std::string("depth stream: ") + what + " section holds " + std::to_string(got) + " bytes, expected " + std::to_string(expect));
  return Status::Ok();
}

}  // namespace

std::vector<uint8_t> EncodeDepthLossless(const DepthImage& d) {
  HAIR_CHECK(d.width > 0 && d.height > 0 && d.width <= 65535 && d.height <= 65535);
  Scratch& s = ThreadScratch();
  const int W = d.width, H = d.height;
  const size_t n = size_t(W) * H;
  s.mask.assign((n + 7) / 8, 0);
  s.residual.resize(n);
  s.escape.clear();
  Header h;
  h.width = uint16_t(W);
  h.height = uint16_t(H);
  Predictor pred(W);
  uint8_t* res = s.residual.data();
  size_t valid = 0;
  for (int v = 0; v < H; ++v) {
    const uint16_t* row = &d.data[size_t(v) * W];
    uint16_t* col = pred.column.data();
    if (v == 0) {
      // Row 0 has no column history: predict from the left.
      uint16_t left = 0;
      for (int u = 0; u < W; ++u) {
        col[u] = left;
        if (row[u]) left = row[u];
      }
    }
    const size_t base = size_t(v) * W;
    for (int u = 0; u < W; ++u) {
      uint16_t x = row[u];
      if (!x) continue;
      s.mask[(base + u) >> 3] |= uint8_t(1u << ((base + u) & 7));
      uint32_t z = ZigZag(int32_t(x) - int32_t(col[u]));
      if (z < kEscape) {
        res[valid++] = uint8_t(z);
      } else {
        res[valid++] = kEscape;
        s.escape.push_back(uint8_t(x));
        s.escape.push_back(uint8_t(x >> 8));
      }
      col[u] = x;
    }
  }
  s.residual.resize(valid);
  h.valid = uint32_t(valid);
  h.escapes = uint32_t(s.escape.size() / 2);
  h.checksum = PixelChecksum(d.data.data(), n);
  std::vector<uint8_t> out(kHeaderBytes);
  h.mask_bytes = uint32_t(Compress(s, s.mask, &out));
  h.residual_bytes = uint32_t(Compress(s, s.residual, &out));
  h.escape_bytes = uint32_t(Compress(s, s.escape, &out));
  WriteHeader(h, out.data());
  uint64_t stream = StreamChecksum(out);
  std::memcpy(out.data() + 40, &stream, 8);
  return out;
}

Result<DepthImage> DecodeDepthLossless(std::span<const uint8_t> in, double unit_m) {
  if (in.size() < kHeaderBytes)
    return DataLoss("depth stream: " + std::to_string(in.size()) + " bytes is shorter than its " + std::to_string(kHeaderBytes) + "-byte header");
  if (std::memcmp(in.data(), "HRDC", 4) != 0) return DataLoss("depth stream: bad magic; not a hair-rig depth stream");
  if (in[4] != kVersion) return DataLoss("depth stream: version " + std::to_string(in[4]) + ", this build reads " + std::to_string(kVersion));
  if (in[5] != 0 || in[10] != 0 || in[11] != 0) return DataLoss("depth stream: reserved header bytes are not zero");
  uint64_t stream;
  std::memcpy(&stream, in.data() + 40, 8);
  if (StreamChecksum(in) != stream) return DataLoss("depth stream: stream checksum mismatch; the bytes were corrupted or cut");
  Header h;
  std::memcpy(&h.width, in.data() + 6, 2);
  std::memcpy(&h.height, in.data() + 8, 2);
  uint32_t f[5];
  std::memcpy(f, in.data() + 12, 20);
  h.mask_bytes = f[0];
  h.residual_bytes = f[1];
  h.escape_bytes = f[2];
  h.valid = f[3];
  h.escapes = f[4];
  std::memcpy(&h.checksum, in.data() + 32, 8);
  const size_t n = size_t(h.width) * h.height;
  if (n == 0) return DataLoss("depth stream: zero width or height");
  const uint64_t body = uint64_t(h.mask_bytes) + h.residual_bytes + h.escape_bytes;
  if (body != in.size() - kHeaderBytes)
    return DataLoss("depth stream: header promises " + std::to_string(body) + " bytes after it, " + std::to_string(in.size() - kHeaderBytes) +
                    " arrived" + (body > in.size() - kHeaderBytes ? " (truncated)" : ""));
  if (h.valid > n || h.escapes > h.valid) return DataLoss("depth stream: pixel counts in the header are impossible");
  Scratch& s = ThreadScratch();
  const uint8_t* p = in.data() + kHeaderBytes;
  HAIR_RETURN_IF_ERROR(Decompress(s, p, h.mask_bytes, (n + 7) / 8, &s.mask, "hole mask"));
  p += h.mask_bytes;
  HAIR_RETURN_IF_ERROR(Decompress(s, p, h.residual_bytes, h.valid, &s.residual, "residual"));
  p += h.residual_bytes;
  HAIR_RETURN_IF_ERROR(Decompress(s, p, h.escape_bytes, size_t(h.escapes) * 2, &s.escape, "escape"));

  DepthImage d(h.width, h.height, unit_m);
  const int W = h.width, H = h.height;
  Predictor pred(W);
  const uint8_t* res = s.residual.data();
  const uint8_t* esc = s.escape.data();
  size_t ri = 0, ei = 0;
  for (int v = 0; v < H; ++v) {
    uint16_t* row = &d.data[size_t(v) * W];
    uint16_t* col = pred.column.data();
    const size_t base = size_t(v) * W;
    uint16_t left = 0;
    for (int u = 0; u < W; ++u) {
      if (!((s.mask[(base + u) >> 3] >> ((base + u) & 7)) & 1)) {
        if (v == 0) col[u] = left;
        continue;
      }
      if (ri == h.valid) return DataLoss("depth stream: the hole mask has more valid pixels than the residuals");
      if (v == 0) col[u] = left;
      uint8_t z = res[ri++];
      int32_t x;
      if (z == kEscape) {
        if (ei == h.escapes) return DataLoss("depth stream: more escapes than escape values");
        x = int32_t(esc[2 * ei]) | (int32_t(esc[2 * ei + 1]) << 8);
        ++ei;
      } else {
        x = int32_t(col[u]) + UnZigZag(z);
      }
      if (x <= 0 || x > 65535) return DataLoss("depth stream: corrupt residual in row " + std::to_string(v));
      row[u] = uint16_t(x);
      col[u] = uint16_t(x);
      left = uint16_t(x);
    }
  }
  if (ri != h.valid || ei != h.escapes) return DataLoss("depth stream: the hole mask and the residuals disagree");
  if (PixelChecksum(d.data.data(), n) != h.checksum) return DataLoss("depth stream: checksum mismatch; the stream is corrupted");
  return d;
}

}  // namespace hair
