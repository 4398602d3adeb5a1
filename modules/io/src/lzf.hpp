#pragma once
// LZF (Marc Lehmann's liblzf format, as PCL's binary_compressed PCD uses it), private to ess::io.

#include <cstddef>
#include <string>

namespace ess::io::detail {

/// Compresses `n` bytes: literal runs (control byte 0..31 = run length - 1) and back references
/// (length - 2 in the control byte's top 3 bits, 7 = one more length byte; 13-bit offset - 1).
std::string lzfCompress(const char* in, std::size_t n);

/// Decompresses `n` bytes into `out` (`out_n` bytes expected). False when the data is malformed
/// or does not decode to exactly `out_n` bytes.
bool lzfDecompress(const char* in, std::size_t n, char* out, std::size_t out_n);

}  // namespace ess::io::detail
