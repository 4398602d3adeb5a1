#include "lzf.hpp"

#include <cstdint>
#include <cstring>
#include <vector>

namespace ess::io::detail {

std::string lzfCompress(const char* in_c, std::size_t n) {
  constexpr std::size_t kMaxOff = 1 << 13, kMaxLen = 264, kMaxLit = 32;
  constexpr int kHashLog = 16;
  const auto* in = reinterpret_cast<const std::uint8_t*>(in_c);
  std::string out_s(n + n / kMaxLit + 16, '\0');
  auto* base = reinterpret_cast<std::uint8_t*>(out_s.data());
  std::uint8_t* op = base;
  std::vector<std::uint32_t> table(std::size_t(1) << kHashLog, 0);  // position + 1 of the last 3-byte sequence
  std::uint8_t* lit_ctrl = op++;
  std::size_t lit = 0, i = 0;
  auto literal = [&](std::uint8_t b) {
    *op++ = b;
    if (++lit == kMaxLit) {
      *lit_ctrl = static_cast<std::uint8_t>(kMaxLit - 1);
      lit = 0;
      lit_ctrl = op++;
    }
  };
  auto hashAt = [&](std::size_t p) {
    const std::uint32_t v = (std::uint32_t(in[p]) << 16) | (std::uint32_t(in[p + 1]) << 8) | in[p + 2];
    return (v * 2654435761u) >> (32 - kHashLog);
  };
  while (i + 2 < n) {
    const std::uint32_t h = hashAt(i);
    const std::size_t ref = table[h];
    table[h] = static_cast<std::uint32_t>(i + 1);
    if (ref > 0 && i - (ref - 1) <= kMaxOff && std::memcmp(in + ref - 1, in + i, 3) == 0) {
      const std::size_t r = ref - 1, off = i - r - 1;
      const std::size_t max_len = std::min(kMaxLen, n - i);
      std::size_t len = 3;
      while (len < max_len && in[r + len] == in[i + len]) ++len;
      if (lit > 0) *lit_ctrl = static_cast<std::uint8_t>(lit - 1);
      else --op;  // no literal run: drop its reserved control byte
      const std::size_t l = len - 2;
      if (l < 7) {
        *op++ = static_cast<std::uint8_t>((off >> 8) + (l << 5));
      } else {
        *op++ = static_cast<std::uint8_t>((off >> 8) + (7 << 5));
        *op++ = static_cast<std::uint8_t>(l - 7);
      }
      *op++ = static_cast<std::uint8_t>(off & 0xff);
      // Hash the match's last positions so that runs (NaN cells, constant fields) chain.
      const std::size_t end = i + len;
      for (std::size_t p = end >= 2 ? end - 2 : i; p < end && p + 2 < n; ++p) table[hashAt(p)] = static_cast<std::uint32_t>(p + 1);
      i = end;
      lit = 0;
      lit_ctrl = op++;
    } else {
      literal(in[i++]);
    }
  }
  while (i < n) literal(in[i++]);
  if (lit > 0) *lit_ctrl = static_cast<std::uint8_t>(lit - 1);
  else --op;
  out_s.resize(static_cast<std::size_t>(op - base));
  return out_s;
}

bool lzfDecompress(const char* in_c, std::size_t n, char* out_c, std::size_t out_n) {
  const auto* ip = reinterpret_cast<const std::uint8_t*>(in_c);
  const std::uint8_t* const in_end = ip + n;
  auto* op = reinterpret_cast<std::uint8_t*>(out_c);
  std::uint8_t* const out_begin = op;
  std::uint8_t* const out_end = op + out_n;
  while (ip < in_end) {
    const unsigned ctrl = *ip++;
    if (ctrl < 32) {
      const std::size_t len = ctrl + 1;
      if (static_cast<std::size_t>(in_end - ip) < len || static_cast<std::size_t>(out_end - op) < len) return false;
      std::memcpy(op, ip, len);
      op += len;
      ip += len;
    } else {
      std::size_t len = ctrl >> 5;
      if (len == 7) {
        if (ip >= in_end) return false;
        len += *ip++;
      }
      len += 2;
      if (ip >= in_end) return false;
      const std::size_t off = ((ctrl & 0x1f) << 8) + *ip++ + 1;
      if (off > static_cast<std::size_t>(op - out_begin) || static_cast<std::size_t>(out_end - op) < len) return false;
      const std::uint8_t* ref = op - off;
      if (off >= len) {
        std::memcpy(op, ref, len);
        op += len;
      } else {
        for (std::size_t k = 0; k < len; ++k) *op++ = *ref++;  // overlapping: byte by byte
      }
    }
  }
  return op == out_end;
}

}  // namespace ess::io::detail
